"""Tables I and II on a real scene (rnr/evaluation/real_scenes.py) with tiny untrained models on the SUN3D fixture,
and the image-free map_centre baseline (rnr/evaluation/localization.py)."""

import dataclasses

import numpy as np
import pytest
import torch

from rnr.config import MapConfig
from rnr.data.real import load_real_scene
from rnr.data.store import SceneFrames
from rnr.data.synthetic import poses_from_angles
from rnr.evaluation.localization import (
    MAP_CENTRE,
    map_centre_records,
    noisy_odometry,
    observed_centre,
    run_sequence,
    summarise,
)
from rnr.evaluation.real_scenes import (
    REAL_METHODS,
    localize_real_scene,
    recon_on_real_scene,
    sample_frames,
    scene_seed,
)
from rnr.evaluation.recon import LpipsMetric, evaluate_scene, full_frames_stride, sample_renders
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.net import LocalizationNet
from rnr.localization.pose import planar_pose
from rnr.mapping.fusion import GlobalMap
from rnr.mapping.registration import MapGrid
from rnr.model import RNRMapModel
from rnr.reporting.recon_table import VARIANT_ORDER
from tests.real_scenes import tiny_config, variant_of


@pytest.fixture(scope="module")
def real(fixture_dir):
    cfg = tiny_config(fixture_dir / "export", eval_real={"max_frames": 10, "full_frames": 4})
    scene = load_real_scene(cfg.data.real[0], cfg)
    torch.manual_seed(0)
    models = {tag: RNRMapModel(cfg.model, variant_of(tag)).eval() for tag in VARIANT_ORDER}
    return cfg, scene, models


@pytest.mark.parametrize("frames, full_frames, stride, kept", [(373, 60, 6, 63), (50, 60, 1, 50), (60, 60, 1, 60),
                                                               (119, 60, 1, 119), (120, 60, 2, 60), (10, 4, 2, 5)])
def test_the_full_stride_is_the_largest_that_leaves_full_frames(frames, full_frames, stride, kept):
    assert full_frames_stride(frames, full_frames) == stride
    assert len(range(0, frames, stride)) == kept >= min(frames, full_frames)


def test_table_one_on_a_real_scene_is_the_synthetic_evaluation_on_its_strided_full_set(real):
    cfg, scene, models = real
    results, maps = recon_on_real_scene(models, scene, cfg, LpipsMetric(False))
    assert list(results) == list(maps) == list(VARIANT_ORDER)
    for tag, r in results.items():
        assert r["full"]["stride"] == 2 and r["full"]["frames"] == 5  # 10 frames, at least 4 of them: every 2nd
        assert r["seen"]["frames"] == len(scene.map_frames) == 1
        assert r["observed_cells_median"] == int((maps[tag].N > 0).sum()) > 0
        assert r["full"]["psnr_over_oracle"] == pytest.approx(r["full"]["psnr"] - r["full"]["oracle_psnr"])
        assert np.isfinite(r["full"]["depth_abs_m"]) and "lpips" not in r["full"]
        assert ("logit_std" in r) == variant_of(tag).weight
    # the same numbers as the synthetic protocol (evaluate_scene) with eval_recon.full_stride set to that stride
    strided = dataclasses.replace(cfg, eval_recon=dataclasses.replace(cfg.eval_recon, full_stride=2))
    again = evaluate_scene(models["true_true"], maps["true_true"], scene, strided, LpipsMetric(False))
    assert again["full"]["psnr"] == pytest.approx(results["true_true"]["full"]["psnr"])


def test_the_figures_show_frames_that_did_not_build_the_map_with_depth_and_oracle(real):
    cfg, scene, models = real
    shown = sample_frames(scene, 4)
    assert len(shown) == 4 and not set(shown.tolist()) & set(scene.map_frames.tolist())
    _, maps = recon_on_real_scene({"false_false": models["false_false"]}, scene, cfg, LpipsMetric(False))
    s = sample_renders(models["false_false"], maps["false_false"], scene, shown)
    assert s["gt"].shape == s["pred"].shape == s["oracle"].shape == (4, *scene.rgb.shape[1:])
    assert s["depth"].shape == s["gt_depth"].shape == (4, *scene.depth.shape[1:])
    assert s["depth"].dtype == np.float32 and s["gt_depth"].dtype == np.uint16
    np.testing.assert_array_equal(s["gt_depth"], scene.depth[shown])
    for k, i in enumerate(shown):  # one colour per oracle image: the frame's mean
        assert (s["oracle"][k] == np.round(scene.rgb[i].reshape(-1, 3).mean(0)).astype(np.uint8)).all()


def nets(cfg):
    torch.manual_seed(1)
    latent = cfg.model.encoder.latent_dim
    return {"rnr_map": LocalizationNet(cfg.localizer, latent, "plain"),
            "proposed": LocalizationNet(cfg.localizer, latent, "weighted")}


def test_table_two_localizes_every_frame_as_one_sequence_with_the_same_odometry(real):
    cfg, scene, models = real
    keyed = {"rnr_map": "false_false", "proposed": "true_true"}
    _, maps = recon_on_real_scene({t: models[t] for t in keyed.values()}, scene, cfg, LpipsMetric(False))
    by_key = {k: maps[t] for k, t in keyed.items()}
    localizer_nets = nets(cfg)
    records = localize_real_scene(cfg, scene, {k: models[t] for k, t in keyed.items()}, by_key, localizer_nets)
    assert tuple(records) == REAL_METHODS
    for method in REAL_METHODS:
        assert [r.frame for r in records[method]] == list(range(len(scene)))
    # rnr_map_pp_pf again, by hand, with the odometry drawn from the data seed and the scene's name
    ev = cfg.eval_localization
    odo = noisy_odometry(planar_pose(scene.poses), ev.odometry_noise_xy, ev.odometry_noise_yaw_deg,
                         np.random.default_rng([cfg.data_seed, scene_seed(scene.name)]))
    loc = CorrelationLocalizer(models["true_true"].encoder, localizer_nets["proposed"], by_key["proposed"], scene.K,
                               cfg.localizer, cfg.particle_filter, seed=cfg.data_seed)
    by_hand = run_sequence(loc, scene, np.arange(len(scene)), odo)
    np.testing.assert_allclose([r.estimate for r in by_hand], [r.estimate for r in records["rnr_map_pp_pf"]])
    centre = observed_centre(by_key["proposed"])
    assert all(np.allclose(r.estimate[:2], centre) for r in records[MAP_CENTRE])


def test_the_map_centre_is_the_mean_of_the_observed_cells_and_has_no_heading_or_time():
    grid = MapGrid(origin_xy=(-2.0, 1.0), size=4, cell_size=0.5)
    N = torch.zeros(4, 4)
    N[0, 0], N[2, 3] = 3.0, 1.0  # cells (u, v) = (0, 0) and (2, 3): centres (-1.75, 1.25) and (-0.75, 2.75)
    gmap = GlobalMap(grid, MapConfig(size=4, cell_size=0.5), False, False, torch.zeros(2, 4, 4), N)
    np.testing.assert_allclose(observed_centre(gmap), [-1.25, 2.0])
    with pytest.raises(ValueError, match="no observed cell"):
        observed_centre(GlobalMap(grid, MapConfig(size=4, cell_size=0.5), False, False, torch.zeros(2, 4, 4),
                                  torch.zeros(4, 4)))
    poses = poses_from_angles(np.array([[-1.25, 2.0, 1.2], [0.75, 2.0, 1.2], [-1.25, 2.3, 1.2]]), np.zeros(3),
                              np.zeros(3), np.zeros(3))
    scene = SceneFrames(name="s", rgb=np.zeros((3, 4, 4, 3), np.uint8), depth=np.zeros((3, 4, 4), np.uint16),
                        poses=poses, K=np.eye(3), frame_ids=np.arange(3), map_frames=np.arange(1), T_align=np.eye(4))
    records = map_centre_records(scene, np.arange(3), np.array([-1.25, 2.0]))
    np.testing.assert_allclose([r.e_dist for r in records], [0.0, 2.0, 0.3], atol=1e-9)
    row = summarise(records, 0.5)
    assert row["e_ori"] is None and row["ms"] is None
    assert row["rr"] == pytest.approx(2 / 3) and row["e_dist"] == pytest.approx(2.3 / 3)


def test_a_variant_mismatch_between_map_and_encoder_is_refused(real):
    cfg, scene, models = real
    _, maps = recon_on_real_scene({"false_false": models["false_false"]}, scene, cfg, LpipsMetric(False))
    with pytest.raises(ValueError, match="not the one the map was built with"):
        localize_real_scene(cfg, scene, {"rnr_map": models["true_true"], "proposed": models["true_true"]},
                            {"rnr_map": maps["false_false"], "proposed": maps["false_false"]}, nets(cfg))
