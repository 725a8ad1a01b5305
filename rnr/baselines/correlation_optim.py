"""RNR-Map with optimisation-based localization, as the paper's navigation baseline runs it: the
correlation localizer estimates the first pose, then photometric optimisation tracks from there."""

from __future__ import annotations

import time

import numpy as np

from rnr.baselines.optim_tracking import OptimTracking
from rnr.localization.api import Estimate, check_odometry, has_valid_depth
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.pose import CameraTilt


class CorrelationThenOptim:
    """``Localizer``: ``correlation`` (no filter) on the first frame with valid depth, ``optim`` afterwards."""

    def __init__(self, correlation: CorrelationLocalizer, optim: OptimTracking, max_depth_m: float):
        self.correlation, self.optim, self.max_depth_m = correlation, optim, max_depth_m
        self.started = False

    def reset(self, initial: np.ndarray | None = None) -> None:
        self.correlation.reset()
        self.started = initial is not None
        if initial is not None:
            self.optim.reset(np.asarray(initial, dtype=np.float64))

    def step(self, rgb: np.ndarray, depth: np.ndarray, odometry_delta: np.ndarray | None,
             tilt: CameraTilt | None = None) -> Estimate:
        t0 = time.perf_counter()
        delta = check_odometry(odometry_delta)
        if not self.started and has_valid_depth(depth, self.max_depth_m):
            est = self.correlation.step(rgb, depth, None, tilt)
            self.optim.reset(est.xya)
            self.started = True
        elif self.started:
            est = self.optim.step(rgb, depth, delta, tilt)
        else:
            est = Estimate(x=np.nan, y=np.nan, yaw=np.nan, predict_only=True)
        est.ms = (time.perf_counter() - t0) * 1000.0
        return est
