"""Table II over a set of test scenes: every method on the same frames and the same noisy odometry.

Methods (:data:`rnr.evaluation.localization.METHODS`): ``rnr_map`` / ``rnr_map_pf`` the original RNR-Map
(unweighted, PE-less maps, plain rotation) without / with the particle filter; ``rnr_map_pp`` /
``rnr_map_pp_pf`` the proposed model chosen by the top-level ``weight`` / ``pe``; ``loc_nerf`` the Loc-NeRF
reimplementation rendering the proposed model's maps. ``rnr_map_optim`` (RNR-Map's optimisation-based tracking
started from its correlation estimate of the first frame) and ``rnr_map_pp_pf_cluster`` (beyond the paper:
``rnr_map_pp_pf``'s own filter read out as its heaviest cluster after every step of the same pass,
``ParticleFilter.estimate("cluster")``) are run beside them, and ``map_centre``, the trivial baseline that
uses no image (every frame at the centre of the proposed map's observed cells; no heading: its e_ori is None).
The rendering baselines run on the first ``eval_localization.baseline_max_frames`` frames of a scene only, so
:func:`assemble` also summarises every method on the frames every method ran on
(:mod:`rnr.evaluation.common_frames`). Per scene there is a kidnapping run of the proposed filter (teleport half
way, odometry does not see the jump).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from rnr.baselines import LocNerf, OptimTracking, RenderMap
from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.evaluation.common_frames import common_frames, common_frames_block, on_frames
from rnr.evaluation.error_breakdown import method_breakdowns
from rnr.evaluation.localization import (
    CORRELATION_METHODS,
    MAP_CENTRE,
    METHODS,
    FrameRecord,
    evaluation_frames,
    failure_headings,
    kidnapped_sequence,
    map_centre_records,
    noisy_odometry,
    observed_centre,
    paired_comparison,
    records_to_arrays,
    recovery_frames,
    run_sequence,
    summarise,
)
from rnr.localization.api import Estimate
from rnr.localization.heatmap import Heatmap
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.net import LocalizationNet
from rnr.localization.pose import camera_tilt, planar_pose
from rnr.mapping.fusion import GlobalMap
from rnr.model import RNRMapModel

EXTRA_METHODS = ("rnr_map_optim", "rnr_map_pp_pf_cluster", MAP_CENTRE)
ALL_METHODS = (*METHODS, *EXTRA_METHODS)
PAIRED = (("rnr_map", "rnr_map_pp"), ("rnr_map_pf", "rnr_map_pp_pf"))
"""(a, b) pairs of ``assemble``'s paired comparisons: RNR-Map++ against RNR-Map, without and with the filter."""
MAP_CENTRE_NOTE = ("no image: every frame placed at the centre of the proposed map's observed cells; no heading "
                   "(e_ori undefined, not the prior's yaw) and no time")
"""The note under Table II's ``map_centre`` row."""
CLUSTER_READ_OUT = "rnr_map_pp_pf_cluster"
"""The extra row: ``rnr_map_pp_pf``'s filter read out as its heaviest cluster (as ``estimate: cluster`` reports)."""


@dataclass
class SceneResult:
    """One scene's evaluation: per-method frame records (all frames, and those the baselines also ran on),
    the kidnapping outcome, the per-frame tracks, the map's observed mask and one example heatmap."""

    name: str
    records: dict[str, list[FrameRecord]]
    baseline_frames: int
    kidnap: dict[str, Any]
    tracks: dict[str, dict[str, np.ndarray]]
    observed: tuple[np.ndarray, tuple[float, float], float]
    example: dict[str, Any] | None = field(default=None)


def _cluster_read_out(localizer: CorrelationLocalizer) -> Estimate | None:
    """The heaviest cluster of ``localizer``'s filter (None before the filter has particles)."""
    f = localizer.filter
    return f.estimate("cluster") if f.initialised else None


def evaluate_scene(cfg: Config, scene: SceneFrames, index: int, models: dict[str, RNRMapModel],
                   maps: dict[str, GlobalMap], nets: dict[str, LocalizationNet], *,
                   with_example: bool = False) -> SceneResult:
    """Every method of Table II on test scene number ``index`` (its noise and filter seeds derive from it).

    ``models``, ``maps`` and ``nets`` are keyed ``rnr_map`` (the false_false autoencoder, its map of this
    scene, the plain-rotation localizer) and ``proposed``.
    """
    lc, ev = cfg.localizer, cfg.eval_localization
    frames = evaluation_frames(scene, ev.frame_stride, ev.max_frames)
    truth = planar_pose(scene.poses[frames])
    odo = noisy_odometry(truth, ev.odometry_noise_xy, ev.odometry_noise_yaw_deg,
                         np.random.default_rng([cfg.data_seed, index]))
    n_base = len(frames) if ev.baseline_max_frames == 0 else min(len(frames), ev.baseline_max_frames)
    seed = cfg.data_seed + index
    localizers = {method: CorrelationLocalizer(models[key].encoder, nets[key], maps[key], scene.K, lc,
                                               cfg.particle_filter if pf else None, seed=seed)
                  for method, (key, pf) in CORRELATION_METHODS.items()}
    records: dict[str, list[FrameRecord]] = {}
    for method, localizer in localizers.items():
        read_outs = {"cluster": partial(_cluster_read_out, localizer)} if method == "rnr_map_pp_pf" else None
        records[method] = run_sequence(localizer, scene, frames, odo, read_outs=read_outs)
    records[CLUSTER_READ_OUT] = [r.read_outs["cluster"] for r in records["rnr_map_pp_pf"]]
    records[MAP_CENTRE] = map_centre_records(scene, frames, observed_centre(maps["proposed"]))
    render_map = RenderMap.from_global_map(models["proposed"].renderer, maps["proposed"])
    records["loc_nerf"] = run_sequence(LocNerf(cfg.loc_nerf, render_map, scene.K, None, seed=seed), scene,
                                       frames[:n_base], odo[:n_base])
    rnr_map_render = RenderMap.from_global_map(models["rnr_map"].renderer, maps["rnr_map"])
    records["rnr_map_optim"] = run_sequence(OptimTracking(cfg.optim, rnr_map_render, scene.K, None, seed=seed),
                                            scene, frames[:n_base], odo[:n_base],
                                            initial=records["rnr_map"][0].estimate)
    kidnap = kidnapping(cfg, scene, index, frames, odo, localizers["rnr_map_pp_pf"])
    g = maps["proposed"].grid
    example = None
    if with_example:
        i = int(frames[len(frames) // 2])
        depth = scene.depth[i].astype(np.float32) / 1000.0
        hm: Heatmap = localizers["rnr_map_pp"].heatmap(scene.rgb[i], depth, camera_tilt(scene.poses[i]))
        example = {"scene": scene.name, "rgb": scene.rgb[i], "heatmap": hm, "truth": planar_pose(scene.poses[i])}
    tracks = {m: records_to_arrays(records[m]) for m in METHODS}
    return SceneResult(scene.name, records, n_base, kidnap, tracks,
                       ((maps["proposed"].N > 0).numpy(), g.origin_xy, g.cell_size), example)


def kidnapping(cfg: Config, scene: SceneFrames, index: int, frames: np.ndarray, odometry: np.ndarray,
               localizer: CorrelationLocalizer) -> dict[str, Any]:
    """The filter's recovery after a teleport half way through ``frames`` (odometry sees an ordinary step)."""
    ev = cfg.eval_localization
    k_frames, jump = kidnapped_sequence(frames)
    k_truth = planar_pose(scene.poses[k_frames])
    k_odo = noisy_odometry(k_truth, ev.odometry_noise_xy, ev.odometry_noise_yaw_deg,
                           np.random.default_rng([cfg.data_seed, index, 1]))
    k_odo[jump] = odometry[min(jump, len(odometry) - 1)]
    k_recs = run_sequence(localizer, scene, k_frames, k_odo)
    return {"jump_m": float(np.hypot(*(k_truth[jump, :2] - k_truth[jump - 1, :2]))),
            "recovery_frames": recovery_frames(k_recs, jump, ev.success_m),
            "frames_after_jump": len(k_frames) - jump}


def assemble(cfg: Config, results: list[SceneResult]) -> dict[str, Any]:
    """``reports/localization.json`` of a run: Table II (``localization.<method>``, each method on every frame it
    ran on), every method on the frames every method ran on (``common_frames``), per scene, kidnapping, how the
    failures are wrong in heading, RNR-Map++ against RNR-Map frame by frame, where each method's error comes from
    (``error_breakdown``), and what was run (timings excepted)."""
    lc, ev = cfg.localizer, cfg.eval_localization
    pooled = {m: [r for res in results for r in res.records[m]] for m in ALL_METHODS}
    table = {m: summarise(pooled[m], ev.success_m) for m in ALL_METHODS}
    common = common_frames_block({res.name: res.records for res in results}, ALL_METHODS, ev.success_m,
                                 ev.frame_stride)
    per_scene = {res.name: {m: summarise(res.records[m], ev.success_m) for m in ALL_METHODS} for res in results}
    kidnap = {res.name: res.kidnap for res in results}
    recov = [v["recovery_frames"] for v in kidnap.values()]
    out = {"localization": {m: {k: table[m][k] for k in ("e_dist", "e_ori", "rr", "ms")}
                            for m in (*METHODS, CLUSTER_READ_OUT, MAP_CENTRE)},
           "extra": {"rnr_map_optim": table["rnr_map_optim"]},
           "details": table, "common_frames": common, "per_scene": per_scene,
           "kidnapping": {"scenes": kidnap, "recovered": sum(r is not None for r in recov),
                          "max_recovery_frames": max((r for r in recov if r is not None), default=None)},
           "frames": {"stride": ev.frame_stride, "per_method": {m: table[m]["frames"] for m in table},
                      "baseline_max_frames": ev.baseline_max_frames},
           "rotations": lc.rotations, "particles": cfg.particle_filter.particles,
           "loc_nerf_note": "Loc-NeRF weights particles by rendering this project's renderer conditioned on the "
                            "scene's RNR-Map++ (the paper's Loc-NeRF trains one NeRF per scene)"}
    out["localization"][MAP_CENTRE]["note"] = MAP_CENTRE_NOTE
    out["failure_headings"] = {m: failure_headings(pooled[m], ev.success_m) for m in CORRELATION_METHODS}
    out["paired"] = {f"{b}_vs_{a}": paired_comparison(pooled[a], pooled[b], ev.success_m) for a, b in PAIRED}
    sequences = {res.name: {m: records_to_arrays(res.records[m]) for m in ALL_METHODS} for res in results}
    out["error_breakdown"] = method_breakdowns(sequences, ALL_METHODS, ev.success_m)
    pf, corr = table["rnr_map_pp_pf"], table["rnr_map_pp"]
    out["pf_reduction_e_dist"] = (corr["e_dist"] - pf["e_dist"]) / corr["e_dist"] if corr["e_dist"] > 0 else math.nan
    return out


def pooled_errors(results: list[SceneResult], method: str, common_to: Sequence[str] = ()) -> list[float]:
    """Distance errors of ``method`` over every scene's frames (for the CDF figure); with ``common_to`` (methods,
    ``method`` among them), only the frames every one of them ran on, so the figure's lines share one frame set."""
    if not common_to:
        return [r.e_dist for res in results for r in res.records[method]]
    return [r.e_dist for res in results
            for r in on_frames(res.records[method], common_frames(res.records, tuple(common_to)))]
