"""The two navigation systems of Table III, built on one environment's maps.

* ``rnr_nav``: RNR-Nav, the proposed model's correlation localizer with the particle filter; the
  goal image is located by the same correlation localizer.
* ``rnr_map_optim``: the original RNR-Map (unweighted, PE-less maps, plain rotation): its correlation
  localizer locates the start and the goal, then optimisation-based tracking refines the pose.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from rnr.baselines.correlation_optim import CorrelationThenOptim
from rnr.baselines.optim_tracking import OptimTracking
from rnr.baselines.render_map import RenderMap
from rnr.config import Config
from rnr.localization.api import Localizer
from rnr.localization.heatmap import Heatmap
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.pose import CameraTilt, wrap_angle
from rnr.mapping import GlobalMap
from rnr.training.autoencoder import RNRMapModel
from rnr.training.localizer import load_localization_net

NAV_METHODS = ("rnr_nav", "rnr_map_optim")
LABELS = {"rnr_nav": "RNR-Nav", "rnr_map_optim": "RNR-Map w/ Optim."}
NETS = Path("models/localizer")
"""Where ``train_localizer`` writes the nets (``<key>.pt``)."""


def heatmap_confidence(hm: Heatmap, radius_m: float = 0.5, yaw_bins: int = 1) -> tuple[np.ndarray, float]:
    """(argmax (x, y, alpha) [3], probability mass within ``radius_m`` and ``yaw_bins`` bins of it).

    A goal image that matches the map puts most of the mass near one pose; one that matches nothing
    spreads it, and the navigator refuses such a goal (``navigation.goal_min_confidence``)."""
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


def goal_locator(localizer: CorrelationLocalizer) -> Callable[[np.ndarray, np.ndarray, CameraTilt | None],
                                                                 tuple[np.ndarray, float]]:
    """``locate_goal(rgb, depth, tilt) -> (xya, confidence)`` for the Navigator from a correlation localizer."""
    def locate(rgb: np.ndarray, depth: np.ndarray, tilt: CameraTilt | None) -> tuple[np.ndarray, float]:
        return heatmap_confidence(localizer.heatmap(rgb, depth, tilt))
    return locate


def build_method(method: str, cfg: Config, models: dict[str, RNRMapModel], maps: dict[str, GlobalMap],
                 K: np.ndarray, tilt: CameraTilt, seed: int) -> tuple[Localizer, Callable]:
    """(localizer, locate_goal) of ``method`` on one environment; ``models`` / ``maps`` keyed ``rnr_map`` /
    ``proposed``, the localizer nets at ``models/localizer/<key>.pt``."""
    lc = cfg.localization
    if method == "rnr_nav":
        net, _ = load_localization_net(NETS / "proposed.pt", lc)  # one read serves the tracker and the goal
        track = CorrelationLocalizer(models["proposed"].encoder, net, maps["proposed"], K, lc, cfg.particle_filter,
                                     seed, tilt)
        goal = CorrelationLocalizer(models["proposed"].encoder, net, maps["proposed"], K, lc, None, tilt=tilt)
        return track, goal_locator(goal)
    if method == "rnr_map_optim":
        net, _ = load_localization_net(NETS / "rnr_map.pt", lc)
        corr = CorrelationLocalizer(models["rnr_map"].encoder, net, maps["rnr_map"], K, lc, None, tilt=tilt)
        optim = OptimTracking(cfg.optim, RenderMap.from_global_map(models["rnr_map"].renderer, maps["rnr_map"]), K,
                              tilt, seed=seed, max_depth_m=cfg.model.map.max_depth_m)
        return CorrelationThenOptim(corr, optim, cfg.model.map.max_depth_m), goal_locator(corr)
    raise ValueError(f"unknown navigation method {method!r}; expected one of {NAV_METHODS}")

