"""Table II over scenes: every method runs on the same frames, the baselines on their share, and the
pooled numbers are the frame-weighted means of the scenes (untrained tiny models: the harness, not accuracy)."""

import dataclasses

import numpy as np
import pytest
import torch

from rnr.config import from_dict
from rnr.evaluation.localization import METHODS, evaluation_frames, noisy_odometry, observed_centre, summarise
from rnr.evaluation.localization_suite import ALL_METHODS, assemble, evaluate_scene
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.net import LocalizationNet
from rnr.localization.particle_filter import cluster_pose_stats
from rnr.localization.pose import camera_tilt, planar_pose
from rnr.mapping import GlobalMap, grid_for_scene, register_frames
from rnr.model import RNRMapModel, Variant, frames_to_tensors
from tests.conftest import tiny_room

TINY = {
    "model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 4, "pe_bands": 2},
              "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8}},
    "localizer": {"window": 12, "rotations": 8, "feature_dim": 4, "unet_width": 4, "unet_levels": 1, "head_width": 2},
    "eval_localization": {"frame_stride": 2, "baseline_max_frames": 3},
    "particle_filter": {"particles": 64},
    "loc_nerf": {"max_particles": 16, "min_particles": 8, "batch_pixels": 8},
    "optim": {"iterations": 2},
}


@pytest.fixture(scope="module")
def setup():
    cfg = from_dict(TINY)
    scenes = [dataclasses.replace(tiny_room(12, 0.5, seed=s), name=f"tiny_{s}") for s in (11, 12)]
    torch.manual_seed(0)
    models, nets = {}, {}
    for key, variant, rotation in (("rnr_map", Variant(False, False), "plain"),
                                   ("proposed", Variant(True, True), "weighted")):
        models[key] = RNRMapModel(cfg.model, variant).eval()
        nets[key] = LocalizationNet(cfg.localizer, 4, rotation).eval()
    maps = []
    for scene in scenes:
        grid = grid_for_scene(scene.poses, cfg.model.map)
        rgb, depth, poses = frames_to_tensors(scene, np.asarray(scene.map_frames))
        K = torch.from_numpy(scene.K.astype(np.float32))
        per = {}
        for key, model in models.items():
            per[key] = GlobalMap.empty(grid, cfg.model.map, 4, weight=model.variant.weight, pe=model.variant.pe)
            with torch.no_grad():
                local = register_frames(model.encoder, rgb, depth, K, poses, grid, cfg.model.map)
            per[key].add(local.S, local.N)
        maps.append(per)
    return cfg, scenes, models, nets, maps


def test_every_method_runs_on_the_scene_frames_and_the_baselines_on_their_share(setup):
    cfg, scenes, models, nets, maps = setup
    res = evaluate_scene(cfg, scenes[0], 0, models, maps[0], nets, with_example=True)
    assert set(res.records) == set(ALL_METHODS)
    n = len(range(0, len(scenes[0]), cfg.eval_localization.frame_stride))
    for m in ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf", "rnr_map_pp_pf_cluster"):
        assert [r.frame for r in res.records[m]] == list(range(0, len(scenes[0]), 2))
    assert len(res.records["loc_nerf"]) == len(res.records["rnr_map_optim"]) == res.baseline_frames == min(n, 3)
    assert res.example is not None and res.example["heatmap"].log_prob.ndim == 3
    assert set(res.tracks) == set(METHODS)
    assert res.kidnap["frames_after_jump"] == n - n // 2
    centre = observed_centre(maps[0]["proposed"])
    assert [r.frame for r in res.records["map_centre"]] == [r.frame for r in res.records["rnr_map"]]
    assert all(np.allclose(r.estimate[:2], centre) and np.isnan(r.estimate[2]) for r in res.records["map_centre"])


def test_assembled_table_pools_frames_and_repeats_every_row_on_the_frames_every_method_ran_on(setup):
    cfg, scenes, models, nets, maps = setup
    results = [evaluate_scene(cfg, s, i, models, maps[i], nets) for i, s in enumerate(scenes)]
    out = assemble(cfg, results)
    for m in METHODS:
        pooled = [r for res in results for r in res.records[m]]
        assert out["localization"][m]["e_dist"] == pytest.approx(np.mean([r.e_dist for r in pooled]))
        assert out["details"][m]["frames"] == len(pooled)
    common = out["common_frames"]
    assert common["frames"] == sum(res.baseline_frames for res in results) == out["details"]["loc_nerf"]["frames"]
    assert common["sequence_frames"] == out["details"]["rnr_map_pp_pf"]["frames"]
    assert common["frame_set"] == ("the first 3 frames of each of the 2 test scenes' evaluation sequences "
                                   "(frame stride 2)")
    assert set(common["methods"]) == set(ALL_METHODS)
    for m in ALL_METHODS:  # every row on the baselines' frames, from its own run over the whole sequence
        base = [r for res in results for r in res.records[m][:res.baseline_frames]]
        assert common["methods"][m] == summarise(base, cfg.eval_localization.success_m) | {
            "frames_run": out["details"][m]["frames"]}
    assert set(out["per_scene"]) == {s.name for s in scenes} and len(out["kidnapping"]["scenes"]) == 2
    pp, pf = out["details"]["rnr_map_pp"]["e_dist"], out["details"]["rnr_map_pp_pf"]["e_dist"]
    assert out["pf_reduction_e_dist"] == pytest.approx((pp - pf) / pp)
    for m in ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf"):
        fh, d = out["failure_headings"][m], out["details"][m]
        assert fh["frames"] == d["frames"] and fh["failures"] == round(d["frames"] * (1 - d["rr"]))
    for a, b in (("rnr_map", "rnr_map_pp"), ("rnr_map_pf", "rnr_map_pp_pf")):
        pair = out["paired"][f"{b}_vs_{a}"]
        assert pair["rr_a"] == out["details"][a]["rr"] and pair["rr_b"] == out["details"][b]["rr"]
        assert pair["e_dist_diff"] == pytest.approx(out["details"][b]["e_dist"] - out["details"][a]["e_dist"])
    for m in ALL_METHODS:
        eb, d = out["error_breakdown"][m], out["details"][m]
        assert eb["frames"] == d["frames"] and eb["rr"] == pytest.approx(d["rr"])
        assert eb["e_dist"] == pytest.approx(d["e_dist"]) and eb["start_up_failures"] + eb["lost_failures"] == \
            eb["failures"]
        assert set(eb["scenes"]) == {s.name for s in scenes}
    assert out["error_breakdown"]["rnr_map"]["confident_failures"] is None  # correlation alone never converges
    mc = out["localization"]["map_centre"]
    assert mc["e_ori"] is None and mc["ms"] is None and "no image" in mc["note"] and 0.0 <= mc["rr"] <= 1.0


def test_the_same_seeded_scene_evaluates_identically_twice(setup):
    cfg, scenes, models, nets, maps = setup
    a = evaluate_scene(cfg, scenes[1], 1, models, maps[1], nets)
    b = evaluate_scene(cfg, scenes[1], 1, models, maps[1], nets)
    for m in ALL_METHODS:  # map_centre's yaw is NaN (no heading): compared as equal
        np.testing.assert_array_equal([r.estimate for r in a.records[m]], [r.estimate for r in b.records[m]])


def test_the_cluster_row_reads_out_the_same_filter_as_the_mean_row(setup):
    """rnr_map_pp_pf_cluster reads rnr_map_pp_pf's own filter out as its heaviest cluster: each of its estimates
    is the heaviest cluster of a default filter's particles, stepped beside it, at that frame."""
    cfg, scenes, models, nets, maps = setup
    assert cfg.particle_filter.estimate == "mean"
    scene, lc, ev, pf = scenes[0], cfg.localizer, cfg.eval_localization, cfg.particle_filter
    res = evaluate_scene(cfg, scene, 0, models, maps[0], nets)
    frames = evaluation_frames(scene, ev.frame_stride, ev.max_frames)
    odo = noisy_odometry(planar_pose(scene.poses[frames]), ev.odometry_noise_xy, ev.odometry_noise_yaw_deg,
                         np.random.default_rng([cfg.data_seed, 0]))
    loc = CorrelationLocalizer(models["proposed"].encoder, nets["proposed"], maps[0]["proposed"], scene.K, lc, pf,
                               seed=cfg.data_seed)
    loc.reset(None)
    for k, (i, mean_rec, cluster_rec) in enumerate(zip(frames, res.records["rnr_map_pp_pf"],
                                                       res.records["rnr_map_pp_pf_cluster"], strict=True)):
        est = loc.step(scene.rgb[i], scene.depth[i].astype(np.float32) / 1000.0, None if k == 0 else odo[k],
                       tilt=camera_tilt(scene.poses[i]))
        np.testing.assert_allclose(est.xya, mean_rec.estimate, atol=1e-9)
        pose, _, _ = cluster_pose_stats(loc.filter.particles, loc.filter.weights, pf.cluster_cell_m,
                                        pf.cluster_yaw_bins)
        np.testing.assert_allclose(pose, cluster_rec.estimate, atol=1e-9)
    out = assemble(cfg, [res])
    assert set(out["localization"]["rnr_map_pp_pf_cluster"]) == {"e_dist", "e_ori", "rr", "ms"}


def test_pooled_errors_common_to_keeps_only_the_frames_every_listed_method_ran_on():
    """The CDF figure's lines share one frame set: a method run on every frame is cut to the frames a partial
    method (Loc-NeRF's share) also ran on, scene by scene; without common_to every frame is pooled."""
    from rnr.evaluation.localization import FrameRecord
    from rnr.evaluation.localization_suite import SceneResult, pooled_errors

    def records(frames, offset):
        return [FrameRecord(frame=f, estimate=np.zeros(3), truth=np.zeros(3), e_dist=offset + f, e_ori=0.0, ms=1.0,
                            predict_only=False, converged=True) for f in frames]
    scenes = [SceneResult(name=f"s{k}", records={"full": records(range(6), 10 * k), "part": records([1, 3], 10 * k)},
                          baseline_frames=2, kidnap={}, tracks={}, observed=(np.zeros((1, 1), bool), (0.0, 0.0), 1.0))
              for k in range(2)]
    assert pooled_errors(scenes, "full") == [0, 1, 2, 3, 4, 5, 10, 11, 12, 13, 14, 15]
    assert pooled_errors(scenes, "full", common_to=("full", "part")) == [1, 3, 11, 13]
    assert pooled_errors(scenes, "part", common_to=("full", "part")) == [1, 3, 11, 13]
