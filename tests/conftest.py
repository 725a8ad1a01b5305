"""Shared test helpers: the repository root and the real fixtures beside the clone."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
FIXTURE = SHARED / "fixtures" / "scannet_sun3d_studyroom"


@pytest.fixture(scope="session")
def fixture_dir() -> Path:
    """The real SUN3D scene in ScanNet's layouts (``export/`` and ``sens/``)."""
    if not FIXTURE.is_dir():
        pytest.fail(f"the shared fixtures are missing: expected {FIXTURE} beside the clone")
    return FIXTURE


def tiny_room(frames: int, map_fraction: float, seed: int = 11):
    """``frames`` noise-free frames of a generated one-room scene at 40 x 30 pixels, f = 32, as SceneFrames."""
    import numpy as np

    from rnr.config import SyntheticConfig
    from rnr.data.resize import map_frame_indices
    from rnr.data.store import SceneFrames
    from rnr.data.synthetic import intrinsics_matrix, make_scene, make_trajectory

    cfg = SyntheticConfig(width=40, height=30, fx=32.0, fy=32.0, cx=19.5, cy=14.5, frames_per_scene=frames, max_rooms=1)
    scene = make_scene(cfg, seed=seed)
    poses = make_trajectory(scene, cfg, np.random.default_rng(seed))
    K = intrinsics_matrix(cfg)
    renders = [scene.render(T, K, 40, 30) for T in poses]
    return SceneFrames(
        name="tiny", rgb=np.stack([r[0] for r in renders]),
        depth=np.stack([np.round(r[1] * 1000).astype(np.uint16) for r in renders]), poses=poses, K=K,
        frame_ids=np.arange(len(poses)), map_frames=map_frame_indices(len(poses), map_fraction), T_align=np.eye(4))


def nav_config(base=None, **flat):
    """A :class:`~rnr.config.NavigationConfig` (``base``, default the defaults) with ``flat`` keys (``max_steps=8``,
    ``goal_search=False``) set in whichever subsection holds them: tests name the keys, not where they live."""
    import dataclasses

    from rnr.config import NavigationConfig

    cfg = NavigationConfig() if base is None else base
    for name, value in flat.items():
        holders = [f.name for f in dataclasses.fields(cfg)
                   if name in {g.name for g in dataclasses.fields(getattr(cfg, f.name))}]
        if len(holders) != 1:
            raise KeyError(f"navigation has no key {name!r}")
        sub = getattr(cfg, holders[0])
        cfg = dataclasses.replace(cfg, **{holders[0]: dataclasses.replace(sub, **{name: value})})
    return cfg
