"""DVC stage ``eval_localization``: Table II on the test scenes (correlation, particle filter, Loc-NeRF).

Methods: ``rnr_map`` / ``rnr_map_pf`` the original RNR-Map (unweighted, PE-less maps, plain rotation)
without / with the particle filter; ``rnr_map_pp`` / ``rnr_map_pp_pf`` the proposed model chosen by the
top-level ``weight`` / ``pe``; ``loc_nerf`` the Loc-NeRF reimplementation rendering the proposed
model's maps.  Every method sees the same frames and the same noisy odometry; times are measured
side by side in this run.  Also a kidnapping run per scene (teleport half way) for the filter.
"""

import math
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rnr.baselines import LocNerf, OptimTracking, RenderMap
from rnr.config import Config
from rnr.evaluation.localization import (
    LABELS,
    METHODS,
    evaluation_frames,
    kidnapped_sequence,
    noisy_odometry,
    records_to_arrays,
    recovery_frames,
    run_sequence,
    summarise,
)
from rnr.io.atomic import atomic_open, atomic_write_json
from rnr.localization.localizer import load_localizer
from rnr.localization.pose import camera_tilt, planar_pose
from rnr.mapping.fusion import load_map
from rnr.reporting.localization_figures import plot_error_cdfs, plot_heatmaps, plot_trajectories
from rnr.training.autoencoder import Variant, load_model, load_split
from stages._common import run_stage

RESIZED = Path("data/resized")
OUT_JSON = Path("reports/localization.json")
TRACKS = Path("data/localization/tracks.npz")
FIGURES = Path("reports/figures")


def main(cfg: Config) -> str:
    t0 = time.perf_counter()
    lc = cfg.localization
    variants = {"rnr_map": Variant(False, False), "proposed": Variant(cfg.weight, cfg.pe)}
    models = {k: load_model(Path(f"models/autoencoder/{v.tag}.pt"), cfg.model, v) for k, v in variants.items()}
    scenes = load_split(RESIZED, "test")
    records = {m: [] for m in METHODS}
    records["rnr_map_optim"] = []
    baseline_records = {m: [] for m in (*METHODS, "rnr_map_optim")}
    kidnap = {}
    tracks, per_scene, examples, backgrounds = {}, {}, [], {}
    for s_idx, scene in enumerate(tqdm(scenes, desc="eval_localization", unit="scene")):
        frames = evaluation_frames(scene, lc.frame_stride, lc.max_frames)
        truth = planar_pose(scene.poses[frames])
        odo = noisy_odometry(truth, lc.odometry_noise_xy, lc.odometry_noise_yaw_deg,
                             np.random.default_rng([cfg.seed, s_idx]))
        n_base = len(frames) if lc.baseline_max_frames == 0 else min(len(frames), lc.baseline_max_frames)
        maps = {k: load_map(Path(f"data/maps/{v.tag}/{scene.name}.pt"), cfg.model.map, cfg.model.encoder.latent_dim,
                            weight=v.weight, pe=v.pe) for k, v in variants.items()}
        localizers = {}
        for key, prefix in (("rnr_map", "rnr_map"), ("proposed", "rnr_map_pp")):
            net_path = Path(f"models/localizer/{key}.pt")
            for suffix, pf in (("", None), ("_pf", cfg.particle_filter)):
                localizers[prefix + suffix] = load_localizer(net_path, models[key].encoder, maps[key], scene.K, lc,
                                                             pf, seed=cfg.seed + s_idx)
        render_map = RenderMap.from_global_map(models["proposed"].renderer, maps["proposed"])
        loc_nerf = LocNerf(cfg.loc_nerf, render_map, scene.K, None, seed=cfg.seed + s_idx)
        scene_out = {}
        for method in ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf"):
            recs = run_sequence(localizers[method], scene, frames, odo)
            records[method] += recs
            baseline_records[method] += recs[:n_base]
            scene_out[method] = summarise(recs, lc.success_m)
            tracks[f"{scene.name}/{method}"] = records_to_arrays(recs)
        recs = run_sequence(loc_nerf, scene, frames[:n_base], odo[:n_base])
        records["loc_nerf"] += recs
        baseline_records["loc_nerf"] += recs
        scene_out["loc_nerf"] = summarise(recs, lc.success_m)
        tracks[f"{scene.name}/loc_nerf"] = records_to_arrays(recs)
        # RNR-Map's optimisation-based tracking, started from its correlation estimate of the first frame
        start = records["rnr_map"][len(records["rnr_map"]) - len(frames)].estimate
        rnr_map_render = RenderMap.from_global_map(models["rnr_map"].renderer, maps["rnr_map"])
        recs = run_sequence(OptimTracking(cfg.optim, rnr_map_render, scene.K, None, seed=cfg.seed + s_idx),
                            scene, frames[:n_base], odo[:n_base], initial=start)
        records["rnr_map_optim"] += recs
        baseline_records["rnr_map_optim"] += recs
        scene_out["rnr_map_optim"] = summarise(recs, lc.success_m)
        # kidnapping: the filter's recovery after a teleport (odometry does not see the jump)
        k_frames, jump = kidnapped_sequence(frames)
        k_truth = planar_pose(scene.poses[k_frames])
        k_odo = noisy_odometry(k_truth, lc.odometry_noise_xy, lc.odometry_noise_yaw_deg,
                               np.random.default_rng([cfg.seed, s_idx, 1]))
        k_odo[jump] = odo[min(jump, len(odo) - 1)]  # the robot believes it made an ordinary step
        k_recs = run_sequence(localizers["rnr_map_pp_pf"], scene, k_frames, k_odo)
        kidnap[scene.name] = {"jump_m": float(np.hypot(*(k_truth[jump, :2] - k_truth[jump - 1, :2]))),
                              "recovery_frames": recovery_frames(k_recs, jump, lc.success_m),
                              "frames_after_jump": len(k_frames) - jump}
        per_scene[scene.name] = scene_out
        g = maps["proposed"].grid
        backgrounds[scene.name] = ((maps["proposed"].N > 0).numpy(), g.origin_xy, g.cell_size)
        if len(examples) < 3:
            i = int(frames[len(frames) // 2])
            depth = scene.depth[i].astype(np.float32) / 1000.0
            hm = localizers["rnr_map_pp"].heatmap(scene.rgb[i], depth, camera_tilt(scene.poses[i]))
            examples.append({"scene": scene.name, "rgb": scene.rgb[i], "heatmap": hm,
                             "truth": planar_pose(scene.poses[i])})
    table = {m: summarise(records[m], lc.success_m) for m in (*METHODS, "rnr_map_optim")}
    same = {m: summarise(baseline_records[m], lc.success_m) for m in (*METHODS, "rnr_map_optim")}
    recov = [v["recovery_frames"] for v in kidnap.values()]
    out = {"localization": {m: {k: table[m][k] for k in ("e_dist", "e_ori", "rr", "ms")} for m in METHODS},
           "extra": {"rnr_map_optim": table["rnr_map_optim"]},
           "details": table, "same_frames_as_baselines": same, "per_scene": per_scene,
           "kidnapping": {"scenes": kidnap, "recovered": sum(r is not None for r in recov),
                          "max_recovery_frames": max((r for r in recov if r is not None), default=None)},
           "frames": {"stride": lc.frame_stride, "per_method": {m: table[m]["frames"] for m in table},
                      "baseline_max_frames": lc.baseline_max_frames},
           "rotations": lc.rotations, "particles": cfg.particle_filter.particles,
           "loc_nerf_note": "Loc-NeRF weights particles by rendering this project's renderer conditioned on the "
                            "scene's RNR-Map++ (the paper's Loc-NeRF trains one NeRF per scene)",
           "threads": torch.get_num_threads(), "seconds": round(time.perf_counter() - t0, 1)}
    pf, corr = table["rnr_map_pp_pf"], table["rnr_map_pp"]
    out["pf_reduction_e_dist"] = (corr["e_dist"] - pf["e_dist"]) / corr["e_dist"] if corr["e_dist"] > 0 else math.nan
    with atomic_open(TRACKS, "wb") as fh:
        np.savez_compressed(fh, **{f"{k}/{a}": v for k, arrs in tracks.items() for a, v in arrs.items()})
    plot_error_cdfs({LABELS[m]: [r.e_dist for r in records[m]] for m in METHODS}, lc.success_m,
                    FIGURES / "loc_error_cdf.png")
    plot_trajectories(tracks, backgrounds, ("rnr_map_pf", "rnr_map_pp_pf"), LABELS, FIGURES / "loc_trajectories.png")
    plot_heatmaps(examples, FIGURES / "loc_heatmaps.png")
    atomic_write_json(OUT_JSON, out)
    return (f"{len(scenes)} scenes, {table['rnr_map_pp_pf']['frames']} frames: " + ", ".join(
        f"{LABELS[m]} {table[m]['e_dist']:.3f} m / RR {100 * table[m]['rr']:.1f} % / {table[m]['ms']:.1f} ms"
        for m in METHODS) + f"; kidnap recovered {out['kidnapping']['recovered']}/{len(kidnap)}")


if __name__ == "__main__":
    run_stage("eval_localization", main)
