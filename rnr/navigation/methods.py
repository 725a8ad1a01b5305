"""The navigation systems of Table III (and one beyond it), built on one environment's maps.

* ``rnr_nav``: RNR-Nav, the proposed model's correlation localizer with the particle filter; the
  goal image is located by the same correlation localizer.
* ``rnr_nav_check``: RNR-Nav checked against the occupancy map (beyond the paper,
  :mod:`rnr.navigation.goal_check`): the goal pose is the heatmap mode (of the first ``goal_candidates``,
  refined) that the goal depth fits best, instead of the heatmap's peak alone; and, with
  ``navigation.goal_check.track_scan``, the particle filter also weighs each frame's depth on the occupancy map.
  With ``navigation.goal_check.goal_photo`` the candidates are also scored by how much of the goal image the mapping
  drive's keyframes confirm from there (:mod:`rnr.navigation.keyframes`), and a goal they do not confirm
  is refused.
* ``rnr_map_optim``: the original RNR-Map (unweighted, PE-less maps, plain rotation): its correlation
  localizer locates the start and the goal, then optimisation-based tracking refines the pose.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import torch

from rnr.baselines.correlation_optim import CorrelationThenOptim
from rnr.baselines.optim_tracking import OptimTracking
from rnr.baselines.render_map import RenderMap
from rnr.config import Config, NavigationConfig
from rnr.localization.api import Localizer
from rnr.localization.heatmap import Heatmap
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.net import LocalizationNet
from rnr.localization.pose import CameraTilt, wrap_angle
from rnr.mapping import GlobalMap
from rnr.model import RNRMapModel
from rnr.navigation.goal_check import (
    GoalCheck,
    LikelihoodField,
    ParticleScanLikelihood,
    check_goal,
    scan_from_depth,
)
from rnr.navigation.keyframes import KeyframeAppearance, goal_points
from rnr.navigation.navigator import GoalNotFound
from rnr.navigation.occupancy import OccupancyMap

NAV_METHODS = ("rnr_nav", "rnr_nav_check", "rnr_map_optim")
LABELS = {"rnr_nav": "RNR-Nav", "rnr_nav_check": "RNR-Nav + goal check", "rnr_map_optim": "RNR-Map w/ Optim."}
"""Where ``train_localizer`` writes the nets (``<key>.pt``)."""


def heatmap_confidence(hm: Heatmap, radius_m: float = 0.5, yaw_bins: int = 1) -> tuple[np.ndarray, float]:
    """(argmax (x, y, alpha) [3], probability mass within ``radius_m`` and ``yaw_bins`` bins of it).

    A goal image that matches the map puts most of the mass near one pose; one that matches nothing
    spreads it, and the navigator refuses such a goal (``navigation.planner.goal_min_confidence``)."""
    best = hm.argmax()
    p = torch.exp(hm.log_prob.double())
    x0, y0 = hm.origin_xy
    xs = x0 + (torch.arange(hm.U, dtype=torch.float64) + 0.5) * hm.cell_size
    ys = y0 + (torch.arange(hm.V, dtype=torch.float64) + 0.5) * hm.cell_size
    near = ((xs[:, None] - best[0]) ** 2 + (ys[None, :] - best[1]) ** 2) <= radius_m ** 2  # [U, V]
    d_bin = torch.as_tensor(np.abs(wrap_angle(hm.angles.numpy() - best[2])) / (2 * math.pi / hm.R))
    bins = d_bin <= yaw_bins + 1e-6  # [R]
    mass = float((p * (bins[:, None, None] & near[None])).sum() / p.sum())
    return best, mass


class HeatmapGoal:
    """``locate_goal(rgb, depth, tilt) -> (xya [3], confidence)`` for the Navigator: the correlation heatmap's
    peak; the confidence is the heatmap mass near it (refused below ``navigation.planner.goal_min_confidence``)."""

    confidence_param = "navigation.planner.goal_min_confidence"

    def __init__(self, localizer: CorrelationLocalizer, cfg: NavigationConfig):
        self.localizer = localizer
        self.min_confidence = cfg.planner.goal_min_confidence

    def __call__(self, rgb: np.ndarray, depth: np.ndarray, tilt: CameraTilt | None) -> tuple[np.ndarray, float]:
        return heatmap_confidence(self.localizer.heatmap(rgb, depth, tilt))


class CheckedGoal:
    """``locate_goal`` whose pose is the heatmap mode that the goal depth fits best on the occupancy map
    (:func:`rnr.navigation.goal_check.check_goal`) and, with ``appearance`` (the mapping drive's keyframes,
    :mod:`rnr.navigation.keyframes`), that looks most like what the keyframes saw from there.

    Refusals (:class:`GoalNotFound`):

    * ``low_inliers``: fewer than ``navigation.goal_check.goal_min_inliers`` of the goal depth's points fit the
      occupancy map
      (without ``appearance`` the Navigator refuses the same goal as ``low_confidence``);
    * ``ambiguous``: another place, farther than ``goal_margin_m``, scores within ``goal_min_margin`` nats:
      the robot says it cannot tell where the goal is instead of driving to one of the places (checked last);
    * ``no_match``: with ``appearance``, less than ``navigation.goal_check.goal_min_photo`` of the goal's points are
      confirmed by a keyframe at the chosen pose (a goal image from somewhere else).

    The returned confidence is the photometric share (the inlier share without ``appearance``), which the
    Navigator holds against ``min_confidence`` / ``confidence_param``.

    ``last`` keeps the last :class:`GoalCheck`."""

    locates_start = True
    """With ``navigation.goal_check.start_check`` the Navigator also locates the first frame with it (the filter's
    start)."""

    def __init__(self, localizer: CorrelationLocalizer, occupancy: OccupancyMap, K: np.ndarray, cfg: NavigationConfig,
                 appearance: KeyframeAppearance | None = None):
        self.localizer, self.K, self.cfg, self.appearance = localizer, np.asarray(K, dtype=np.float64), cfg, appearance
        self.field = LikelihoodField(occupancy, cfg.goal_check.goal_scan_sigma_m, cfg.goal_check.goal_scan_kappa)
        if appearance is None:
            self.min_confidence = cfg.goal_check.goal_min_inliers
            self.confidence_param = "navigation.goal_check.goal_min_inliers"
        else:
            self.min_confidence = cfg.goal_check.goal_min_photo
            self.confidence_param = "navigation.goal_check.goal_min_photo"
        self.last: GoalCheck | None = None

    def __call__(self, rgb: np.ndarray, depth: np.ndarray, tilt: CameraTilt | None) -> tuple[np.ndarray, float]:
        tilt = tilt or self.localizer.tilt
        hm = self.localizer.heatmap(rgb, depth, tilt)
        shares = None
        if self.appearance is not None:
            points = goal_points(rgb, depth, self.K, tilt, self.cfg)
            shares = lambda poses: self.appearance.share(poses, points, tilt)  # noqa: E731
        self.last = check_goal(hm, self.field, scan_from_depth(depth, self.K, tilt, self.cfg), self.cfg, shares)
        if self.appearance is not None and not self.last.inliers >= self.cfg.goal_check.goal_min_inliers:
            raise GoalNotFound(f"goal image does not fit the occupancy map: inlier share {self.last.inliers:.3g} is "
                               f"below navigation.goal_check.goal_min_inliers = {self.cfg.goal_check.goal_min_inliers}",
                               "low_inliers",
                               self.last.inliers)
        if self.appearance is not None and not self.last.photo_share >= self.cfg.goal_check.goal_min_photo:
            raise GoalNotFound(f"goal image matches nothing the mapping drive saw: a keyframe confirms "
                               f"{self.last.photo_share:.3g} of its points at the best pose, below "
                               f"navigation.goal_check.goal_min_photo = {self.cfg.goal_check.goal_min_photo}",
                               "no_match",
                               self.last.photo_share)
        if self.last.margin < self.cfg.goal_check.goal_min_margin:
            raise GoalNotFound(f"goal image is ambiguous: a place more than navigation.goal_check.goal_margin_m = "
                               f"{self.cfg.goal_check.goal_margin_m} m away fits it within {self.last.margin:.2f} "
                               f"nats, below navigation.goal_check.goal_min_margin = "
                               f"{self.cfg.goal_check.goal_min_margin}", "ambiguous",
                               self.last.margin)
        confidence = self.last.inliers if self.appearance is None else self.last.photo_share
        return self.last.xya, confidence


def build_method(method: str, cfg: Config, models: dict[str, RNRMapModel], nets: dict[str, LocalizationNet],
                 maps: dict[str, GlobalMap], K: np.ndarray, tilt: CameraTilt, seed: int,
                 occupancy: OccupancyMap | None = None,
                 keyframes: KeyframeAppearance | None = None) -> tuple[Localizer, Callable]:
    """(localizer, locate_goal) of ``method`` on one environment; ``models`` / ``nets`` (the trained localizers,
    :func:`~rnr.localization.net.load_localization_nets`) / ``maps`` keyed ``rnr_map`` / ``proposed`` (each
    method uses its own); ``occupancy`` is needed by
    ``rnr_nav_check``, and ``keyframes`` too when ``navigation.goal_check.goal_photo`` is on."""
    lc = cfg.localizer
    if method in ("rnr_nav", "rnr_nav_check"):
        net = nets["proposed"]  # the tracker and the goal locator share it
        if method == "rnr_nav_check" and occupancy is None:
            raise ValueError("rnr_nav_check needs the environment's occupancy map")
        if method == "rnr_nav_check" and cfg.navigation.goal_check.goal_photo and keyframes is None:
            raise ValueError("rnr_nav_check with navigation.goal_check.goal_photo needs the mapping drive's keyframes")
        extra = ParticleScanLikelihood(occupancy, K, cfg.navigation) \
            if method == "rnr_nav_check" and cfg.navigation.goal_check.track_scan else None
        track = CorrelationLocalizer(models["proposed"].encoder, net, maps["proposed"], K, lc, cfg.particle_filter,
                                     seed, tilt, extra_likelihood=extra,
                                     recovery_at_known_start=method == "rnr_nav"
                                     or cfg.navigation.goal_check.track_recovery)
        goal = CorrelationLocalizer(models["proposed"].encoder, net, maps["proposed"], K, lc, None, tilt=tilt)
        if method == "rnr_nav":
            return track, HeatmapGoal(goal, cfg.navigation)
        return track, CheckedGoal(goal, occupancy, K, cfg.navigation,
                                  keyframes if cfg.navigation.goal_check.goal_photo else None)
    if method == "rnr_map_optim":
        net = nets["rnr_map"]
        corr = CorrelationLocalizer(models["rnr_map"].encoder, net, maps["rnr_map"], K, lc, None, tilt=tilt)
        optim = OptimTracking(cfg.optim, RenderMap.from_global_map(models["rnr_map"].renderer, maps["rnr_map"]), K,
                              tilt, seed=seed, max_depth_m=cfg.model.map.max_depth_m)
        return CorrelationThenOptim(corr, optim, cfg.model.map.max_depth_m), HeatmapGoal(corr, cfg.navigation)
    raise ValueError(f"unknown navigation method {method!r}; expected one of {NAV_METHODS}")

