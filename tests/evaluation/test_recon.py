"""Map building of a test scene (F_reg timings, the weight head's spread) and Table I's measures: renders, the
mean-colour oracle on the same frames, and the rendered depth against the sensor's."""

import numpy as np
import pytest
import torch

from rnr.config import from_dict
from rnr.evaluation.recon import (
    LpipsMetric,
    build_scene_map,
    depth_errors,
    evaluate_scene,
    evaluation_sets,
    image_metrics,
    mean_colour_image,
)
from rnr.model import RNRMapModel, Variant
from tests.reliability.tiny_project import TINY_PARAMS, tiny_frames


def tiny_model(variant: Variant):
    """(config, a 13-frame tiny scene, a seeded untrained model of ``variant`` in eval mode)."""
    cfg = from_dict(TINY_PARAMS)
    torch.manual_seed(0)
    return cfg, tiny_frames(13), RNRMapModel(cfg.model, variant).eval()


def test_build_scene_map_reports_the_weight_heads_logit_spread():
    cfg, scene, weighted = tiny_model(Variant(weight=True, pe=False))
    _, fresh = build_scene_map(weighted, scene, cfg)
    assert fresh["logit_std"] == 0.0 and fresh["logit_saturated"] == 0.0  # the head starts at zero
    with torch.no_grad():
        weighted.encoder.logit_head.bias.fill_(40.0)  # the dead head: every logit at +bound, beta uniform
    _, stuck = build_scene_map(weighted, scene, cfg)
    assert stuck["logit_saturated"] == 1.0 and stuck["logit_std"] < 1e-3
    assert fresh["observed_cells"] == stuck["observed_cells"] > 0 and fresh["freg_ms_median"] > 0
    _, plain = build_scene_map(RNRMapModel(cfg.model, Variant(weight=False, pe=False)).eval(), scene, cfg)
    assert "logit_std" not in plain and plain["observed_cells"] == fresh["observed_cells"]


def test_the_mean_colour_oracle_and_the_depth_errors_against_their_references():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (6, 8, 3), dtype=np.uint8)
    flat = mean_colour_image(img)
    assert flat.dtype == np.uint8 and flat.shape == img.shape
    assert np.array_equal(flat[2, 3], np.round(img.reshape(-1, 3).mean(0)).astype(np.uint8))
    assert (flat == flat[0, 0]).all()
    sensor = np.array([[1000, 0], [2000, 4000]], np.uint16)  # mm, 0 = invalid
    pred = np.array([[1.5, 9.0], [2.0, 3.0]], np.float32)  # m
    errors = depth_errors(pred, sensor)
    assert errors["depth_abs_m"] == pytest.approx((0.5 + 0.0 + 1.0) / 3)
    assert errors["depth_abs_rel"] == pytest.approx((0.5 / 1 + 0.0 + 1.0 / 4) / 3)
    assert all(np.isnan(v) for v in depth_errors(pred, np.zeros_like(sensor)).values())


def test_evaluate_scene_sets_each_render_beside_the_oracle_on_the_same_frames():
    cfg, scene, model = tiny_model(Variant(weight=True, pe=True))
    gmap, _ = build_scene_map(model, scene, cfg)
    out = evaluate_scene(model, gmap, scene, cfg, LpipsMetric(False))
    for name in ("seen", "full"):
        s = out[name]
        assert s["psnr_over_oracle"] == pytest.approx(s["psnr"] - s["oracle_psnr"])
        assert s["depth_abs_m"] > 0 and 0 < s["depth_abs_rel"] and 0 < s["oracle_ssim"] <= 1
    full = evaluation_sets(scene, cfg.eval_recon.full_stride, cfg.eval_recon.max_seen)["full"]
    oracle = np.mean([image_metrics(mean_colour_image(scene.rgb[i]), scene.rgb[i])["psnr"] for i in full])
    assert out["full"]["oracle_psnr"] == pytest.approx(oracle) and out["full"]["stride"] == cfg.eval_recon.full_stride
