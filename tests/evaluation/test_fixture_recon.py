"""Table I on the real fixture scene: the harness on the real SUN3D frames with tiny untrained models."""

import numpy as np
import pytest
import torch

from rnr.config import from_dict
from rnr.evaluation.fixture_recon import load_real_scene, recon_on_scene
from rnr.evaluation.recon import LpipsMetric
from rnr.model import RNRMapModel, Variant

TINY = {"model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 4, "pe_bands": 2},
                  "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8}}}


@pytest.fixture(scope="module")
def real_scene(fixture_dir):
    cfg = from_dict(TINY)
    scene, info = load_real_scene(fixture_dir / "export", "scene_sun3d_studyroom", cfg)
    return cfg, scene, info


def test_the_real_scene_is_resized_to_focal_128_with_gravity_estimated(real_scene):
    _, scene, info = real_scene
    assert scene.K[0, 0] == scene.K[1, 1] == 128.0
    assert len(scene) == 49  # 50 frames, frame 17's pose is -inf (dropped and counted)
    assert 1 <= len(scene.map_frames) < len(scene) and info["gravity"]["mode"] == "auto"


@pytest.mark.parametrize("variant", [Variant(False, False), Variant(True, True)])
def test_every_frame_is_rendered_once_into_seen_unseen_and_full(real_scene, variant):
    cfg, scene, _ = real_scene
    torch.manual_seed(0)
    model = RNRMapModel(cfg.model, variant).eval()
    out = recon_on_scene(model, scene, cfg, LpipsMetric(False))
    n, seen = len(scene), len(scene.map_frames)
    assert (out["seen"]["frames"], out["unseen"]["frames"], out["full"]["frames"]) == (seen, n - seen, n)
    full = (seen * out["seen"]["psnr"] + (n - seen) * out["unseen"]["psnr"]) / n
    assert out["full"]["psnr"] == pytest.approx(full)
    assert np.isfinite(out["full"]["map_gain_db"]) and out["map"]["observed_cells"] > 0
    s = out["samples"]
    assert not set(s["frames"].tolist()) & {int(i) for i in scene.map_frames}
    assert s["gt"].shape == s["pred"].shape == (len(s["frames"]), *scene.rgb.shape[1:]) and s["pred"].dtype == np.uint8
    assert "lpips" not in out["full"]
