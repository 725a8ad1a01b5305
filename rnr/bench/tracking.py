"""One tracking step of each localizer on the same frame, and a navigation decision.

The protocol, identical for every localizer so that their ratios compare like with like: before each
timed call the localizer is ``reset`` to the previous frame's true pose (untimed), then one
``step(rgb, depth, odometry_delta, tilt)`` is timed on the query frame with the true body-frame
odometry between the two frames.  The baselines keep their particles and poses on the CPU, so the three
localizers all run on the CPU here.  Modules are imported inside the functions.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from rnr.baselines.loc_nerf import LocNerf
from rnr.baselines.optim_tracking import OptimTracking
from rnr.baselines.render_map import RenderMap
from rnr.bench.components import ComponentResult, time_call
from rnr.bench.inputs import UNTRAINED_NOTE
from rnr.bench.localization import LocalizationCase, localization_case
from rnr.config import Config
from rnr.localization.api import Estimate
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.pose import body_delta, planar_pose
from rnr.navigation import goal_check as gc
from rnr.navigation.keyframes import KeyframeAppearance, goal_points
from rnr.navigation.navigator import GoalNotFound, Navigator
from rnr.navigation.occupancy import FREE, OCCUPIED, OccupancyMap
from rnr.rendering import MapRenderer

CPU = torch.device("cpu")

GSN_RENDERER = {"layers": 8, "width": 128, "pe_bands": 10, "samples": 64}
"""The renderer's cost-setting sizes in GSN and in ``configs/paper.yaml`` (a test holds them equal).

The rendering baselines cost what their renderer costs: the paper's Loc-NeRF renders with its own NeRF
(64 coarse + 64 fine samples per ray), ours with this project's renderer, by default 4 layers x 64 with
24 samples, about 20x cheaper per ray than at these sizes.  ``bench.gsn_renderer`` times both baselines
a second time at these sizes, so their ratios to ours can be read at the paper profile's renderer too."""


def gsn_renderer_config(cfg: Config) -> Config | None:
    """``cfg`` with ``model.renderer`` at ``GSN_RENDERER``'s sizes, or None when it already has them."""
    renderer = dataclasses.replace(cfg.model.renderer, **GSN_RENDERER)
    if renderer == cfg.model.renderer:
        return None
    return dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, renderer=renderer))


@dataclass
class TrackingStep:
    """The step every localizer is timed on: frame ``rgb`` [H, W, 3] uint8 / ``depth`` [H, W] m at ``K`` [3, 3],
    ``start`` (x, y, alpha) of the previous frame, body-frame ``delta`` [3], the known ``tilt``."""

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    start: np.ndarray
    delta: np.ndarray
    tilt: Any
    truth: np.ndarray


def tracking_step(case: LocalizationCase) -> TrackingStep:
    """The case's query frame, with the previous frame's pose as the start."""
    i = case.query_index
    poses = case.inputs.poses
    start, truth = planar_pose(poses[i - 1]), planar_pose(poses[i])
    rgb, depth = case.frame
    return TrackingStep(rgb, depth, case.inputs.K, start, body_delta(start, truth), case.tilt, truth)


def render_map(cfg: Config, case: LocalizationCase) -> Any:
    """The rendering baselines' scene: a seeded, untrained renderer over the case's global map."""
    torch.manual_seed(cfg.data_seed)
    renderer = MapRenderer(cfg.model.renderer, cfg.model.encoder.latent_dim)
    gmap = case.gmap
    return RenderMap(renderer, gmap.latents().detach().cpu(), gmap.grid.origin_xy, gmap.grid.cell_size,
                     (gmap.N > 0).cpu())


def time_localizer(cfg: Config, name: str, localizer: Any, step: TrackingStep, sizes: dict[str, Any],
                   note: str) -> ComponentResult:
    """Time ``localizer.step`` on ``step``, reset to ``step.start`` before each call (untimed)."""
    timing = time_call(cfg, lambda: localizer.step(step.rgb, step.depth, step.delta, step.tilt),
                       setup=lambda: localizer.reset(step.start))
    h, w = step.rgb.shape[:2]
    return ComponentResult(name, timing, "cpu", {"width": w, "height": h} | sizes, f"{note}; {UNTRAINED_NOTE}")


def renderer_sizes(cfg: Config) -> dict[str, int]:
    """The renderer's cost-setting sizes (``GSN_RENDERER``'s keys) in ``cfg``."""
    return {k: getattr(cfg.model.renderer, k) for k in GSN_RENDERER}


def loc_nerf_step(cfg: Config, case: LocalizationCase | None = None, suffix: str = "") -> ComponentResult:
    """``LocNerf.step`` from a known start (``loc_nerf.max_particles`` particles) on the query frame, named
    ``loc_nerf_step`` + ``suffix``."""
    case = case or localization_case(cfg, CPU)
    step = tracking_step(case)
    c = cfg.loc_nerf
    loc = LocNerf(c, render_map(cfg, case), step.K, step.tilt, seed=cfg.data_seed)
    loc.reset(step.start)
    sizes = {"particles": int(loc.particles.shape[0]), "pixels": c.batch_pixels, "downsample": c.downsample,
             "renderer": renderer_sizes(cfg)}
    return time_localizer(cfg, "loc_nerf_step" + suffix, loc, step, sizes,
                          "renders batch_pixels rays for every particle, MSE^-power weights, resampling")


def optim_step(cfg: Config, case: LocalizationCase | None = None, suffix: str = "") -> ComponentResult:
    """``OptimTracking.step`` (``optim.iterations`` Adam steps of ``optim.rays`` rendered rays) on the query frame,
    named ``optim_step`` + ``suffix``."""
    case = case or localization_case(cfg, CPU)
    step = tracking_step(case)
    o = cfg.optim
    loc = OptimTracking(o, render_map(cfg, case), step.K, step.tilt, seed=cfg.data_seed,
                        max_depth_m=cfg.model.map.max_depth_m)
    sizes = {"iterations": o.iterations, "rays": o.rays, "renderer": renderer_sizes(cfg)}
    return time_localizer(cfg, "optim_step" + suffix, loc, step, sizes,
                          "photometric + depth L1 pose optimisation through the renderer (autograd)")


def true_occupancy(cfg: Config, scene: Any) -> OccupancyMap:
    """The benchmark scene's true occupancy grid at ``navigation.occupancy.occupancy_resolution``: the benchmark
    walk's cameras (1-1.7 m high) see too little floor for ``OccupancyMap.from_frames``."""
    resolution = cfg.navigation.occupancy.occupancy_resolution
    occupied, origin = scene.occupancy_grid(resolution)
    return OccupancyMap(np.where(occupied, OCCUPIED, FREE).astype(np.uint8), origin, resolution)


def navigation_decision(cfg: Config, case: LocalizationCase | None = None) -> list[ComponentResult]:
    """Navigation decisions on the benchmark scene's true occupancy grid: ``Navigator.decide`` (the
    navigation module alone, the localizer excluded) with a fresh plan (A*, shortcuts, local goal) and on a
    kept path, and ``Navigator.act`` (RNR-Nav's localizer step with the particle filter, then decide) with a
    fresh plan."""
    case = case or localization_case(cfg, CPU)
    step = tracking_step(case)
    inputs = case.inputs
    occupancy = true_occupancy(cfg, inputs.scene)
    localizer = CorrelationLocalizer(case.encoder, case.net, case.gmap, step.K, cfg.localizer, cfg.particle_filter,
                                     seed=cfg.data_seed, tilt=step.tilt)
    goals = planar_pose(inputs.poses[::-1])
    target: list[np.ndarray] = []
    nav = Navigator(localizer, occupancy, cfg.navigation, lambda rgb, depth, tilt: (target[0], 1.0))
    for goal in goals:  # the farthest pose along the walk that a safe path reaches from the start
        target[:] = [goal]
        try:
            nav.set_goal(step.rgb, step.depth, step.tilt, start=step.start)
            break
        except GoalNotFound:
            continue
    else:
        raise ValueError("navigation_decision: no pose of the benchmark walk is reachable by a safe path")
    estimate = Estimate(*(float(v) for v in step.start))
    distance = float(np.hypot(*(target[0][:2] - step.start[:2])))
    sizes = {"occupancy_cells": list(occupancy.shape), "resolution": occupancy.resolution,
             "goal_distance_m": round(distance, 3)}
    plan = time_call(cfg, lambda: nav.decide(estimate), setup=lambda: nav.reset(step.start))
    nav.reset(step.start)
    nav.decide(estimate)
    follow = time_call(cfg, lambda: nav.decide(estimate))
    act = time_call(cfg, lambda: nav.act(step.rgb, step.depth, step.delta, step.tilt),
                    setup=lambda: nav.reset(step.start))
    note = "Navigator.decide: the localizer excluded"
    return [ComponentResult("nav_decide_plan", plan, "cpu", sizes, f"{note}; with a fresh A* plan"),
            ComponentResult("nav_decide", follow, "cpu", sizes, f"{note}; following the kept path"),
            ComponentResult("nav_act_plan", act, "cpu", sizes, "Navigator.act: the localizer included (RNR-Nav's "
                            f"step with the particle filter, then decide with a fresh A* plan); {UNTRAINED_NOTE}")]


GOAL_KEYFRAME_STRIDE = 3
"""Every third frame of the benchmark walk is a keyframe of the goal check's photometric term."""


def goal_check(cfg: Config, case: LocalizationCase | None = None) -> list[ComponentResult]:
    """RNR-Nav + goal check's locating of one goal image (``CheckedGoal``'s work after the heatmap:
    :func:`rnr.navigation.goal_check.check_goal` with the keyframes' photometric term, on the benchmark scene's true
    occupancy grid and every third frame of its walk as keyframes), as it runs (``goal_check``: the photometric
    shares only of the candidates that can decide) and with every candidate's share scored
    (``goal_check_all_shares``, the plain reference; the same goal pose and margin)."""
    case = case or localization_case(cfg, CPU)
    step = tracking_step(case)
    inputs, nav = case.inputs, cfg.navigation
    occupancy = true_occupancy(cfg, inputs.scene)
    localizer = CorrelationLocalizer(case.encoder, case.net, case.gmap, step.K, cfg.localizer, None,
                                     seed=cfg.data_seed, tilt=step.tilt)
    hm = localizer.heatmap(step.rgb, step.depth, step.tilt)
    field = gc.LikelihoodField(occupancy, nav.goal_check.goal_scan_sigma_m, nav.goal_check.goal_scan_kappa)
    scan = gc.scan_from_depth(step.depth, step.K, step.tilt, nav)
    sel = np.arange(0, inputs.n_frames, GOAL_KEYFRAME_STRIDE)
    keyframes = KeyframeAppearance(inputs.rgb[sel], inputs.depth[sel], inputs.poses[sel], inputs.K, nav)
    points = goal_points(step.rgb, step.depth, inputs.K, step.tilt, nav)

    def shares(poses: np.ndarray) -> np.ndarray:
        return keyframes.share(poses, points, step.tilt)

    def check(prune: bool) -> gc.GoalCheck:
        return gc.check_goal(hm, field, scan, nav, shares, prune_photo=prune)

    result = check(True)
    sizes = {"occupancy_cells": list(occupancy.shape), "resolution": occupancy.resolution,
             "candidates": len(result.candidates), "scored_shares": int(np.isfinite(result.photo).sum()),
             "keyframes": len(keyframes), "scan_points": len(scan), "goal_points": len(points),
             "search_poses": len(gc.search_grid(field, nav.goal_check.goal_search_stride_m,
                                                nav.goal_check.goal_search_yaw_bins))}
    note = (f"heatmap candidates + yaw sweep + scan search + refinement + keyframe shares; {UNTRAINED_NOTE} "
            f"(the heatmap's modes, not the time, depend on them)")
    return [ComponentResult("goal_check", time_call(cfg, lambda: check(True), memory=False), "cpu", sizes,
                            f"{note}; shares of the candidates that can decide"),
            ComponentResult("goal_check_all_shares", time_call(cfg, lambda: check(False), memory=False), "cpu",
                            sizes, f"{note}; every candidate's share (the plain reference)")]


def localization_step(cfg: Config, case: LocalizationCase | None = None, particle_filter: bool = True,
                      encoder: torch.nn.Module | None = None, suffix: str = "") -> ComponentResult:
    """``CorrelationLocalizer.step`` (query map, heatmap, and with ``particle_filter`` the filter's predict +
    update + estimate, ``particle_filter.particles`` particles) on the query frame; ``encoder`` (default the
    case's) e.g. an ``rnr.inference.fast_encoder.InferenceEncoder``, named with ``suffix``."""
    case = case or localization_case(cfg, CPU)
    step = tracking_step(case)
    pf_cfg = cfg.particle_filter if particle_filter else None
    loc = CorrelationLocalizer(encoder if encoder is not None else case.encoder, case.net, case.gmap, step.K,
                               cfg.localizer, pf_cfg, seed=cfg.data_seed, tilt=step.tilt)
    u0, v0, h, w = loc.key.box
    sizes = {"map_size": case.gmap.grid.size, "key_box": [h, w], "rotations": cfg.localizer.rotations,
             "particles": cfg.particle_filter.particles if particle_filter else 0}
    if particle_filter:
        return time_localizer(cfg, "localization_pf_step" + suffix, loc, step, sizes,
                              "RNR-Nav: query map + heatmap + particle filter predict / update / estimate")
    return time_localizer(cfg, "localization_corr_step" + suffix, loc, step, sizes,
                          "correlation only: query map + heatmap + argmax + heatmap covariance")


def localization_pf_step(cfg: Config, case: LocalizationCase | None = None) -> ComponentResult:
    """The proposed localizer's step with the particle filter (``localization_step``)."""
    return localization_step(cfg, case, particle_filter=True)
