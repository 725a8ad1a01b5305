"""Shared by the real-bag tests: the HoloLens fixture scene and a tiny configuration to record and replay it."""

from tests.conftest import SHARED

SCENE = SHARED / "fixtures" / "hololens_office" / "export" / "hololens_office"


def tiny_bag_config(particles: int, max_frames: int, map_share: float) -> dict:
    """Tiny networks, ``particles`` in the filter, the fixture's first ``max_frames`` frames of which ``map_share``
    build the maps (at least 18 mapping frames find the floor: docs/robot-logs.md)."""
    return {
        "model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 4, "pe_bands": 2},
                  "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8}},
        "localizer": {"window": 12, "rotations": 8, "feature_dim": 4, "unet_width": 4, "unet_levels": 1,
                      "head_width": 2},
        "particle_filter": {"particles": particles},
        "resize": {"gravity_frames": 20},
        "real_bag": {"record": {"max_frames": max_frames}, "replay": {"map_share": map_share}},
    }
