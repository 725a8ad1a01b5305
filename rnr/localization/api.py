"""The online localization interface shared by RNR-Nav's localizer and the baselines.

A robot loop calls ``reset()`` once and then ``step(rgb, depth, odometry_delta)`` per frame:

* ``rgb`` [H, W, 3] uint8 and ``depth`` [H, W] float32 metres (0 or non-finite = invalid), both at
  the localizer's intrinsics (fx = fy = 128 after ``rnr.data.resize``);
* ``odometry_delta`` (dx, dy, dalpha) [3] in the body frame of the previous pose
  (``rnr.localization.pose.body_delta``), or None for the first frame;
* ``tilt`` the known camera height, pitch and roll (a robot's fixed mount by default).

A frame without valid depth is a predict-only step (``Estimate.predict_only``); a non-finite
odometry delta is a ValueError.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from rnr.localization.pose import CameraTilt


@dataclass
class Estimate:
    """A pose estimate in the map's world frame: metres and radians; ``covariance`` [3, 3] of (x, y, alpha)."""

    x: float
    y: float
    yaw: float
    covariance: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))
    converged: bool = False
    predict_only: bool = False
    ms: float = float("nan")
    """Wall time of the step that produced this estimate, milliseconds."""

    @property
    def xya(self) -> np.ndarray:
        return np.array([self.x, self.y, self.yaw], dtype=np.float64)


class Localizer(Protocol):
    """Anything that tracks a 3-DoF pose frame by frame (ours, Loc-NeRF, optimisation-based)."""

    def reset(self, initial: np.ndarray | None = None) -> None:
        """Forget the track; ``initial`` (x, y, alpha) [3] if a start pose is known (global otherwise)."""

    def step(self, rgb: np.ndarray, depth: np.ndarray, odometry_delta: np.ndarray | None,
             tilt: CameraTilt | None = None) -> Estimate:
        """One frame in, one estimate out."""


def check_odometry(odometry_delta: np.ndarray | None) -> np.ndarray | None:
    """``odometry_delta`` as float64 [3], or None; raises ValueError on a wrong shape or a non-finite value."""
    if odometry_delta is None:
        return None
    d = np.asarray(odometry_delta, dtype=np.float64)
    if d.shape != (3,):
        raise ValueError(f"odometry_delta must be (dx, dy, dalpha), got shape {d.shape}")
    if not np.isfinite(d).all():
        raise ValueError(f"odometry_delta is not finite: {d.tolist()}")
    return d


def has_valid_depth(depth: np.ndarray, max_depth_m: float) -> bool:
    """True when at least one pixel of ``depth`` [H, W] metres is finite and in (0, max_depth_m]."""
    d = np.asarray(depth)
    return bool((np.isfinite(d) & (d > 0) & (d <= max_depth_m)).any())
