"""Closed-loop image-goal episodes (Table III): a simulated Jackal, a Navigator, a goal image, a verdict.

An episode starts the robot at one landmark and gives it the goal image taken at another.  Every
step the robot observes (RGB + Kinect-like depth), the navigator localizes and decides, and the
robot executes the action with actuation noise while its wheel odometry drifts.  The episode ends
when the navigator says STOP (success when the *true* pose is within ``navigation.sim.success_m`` of
the goal landmark), when the robot collides (failure), or after ``navigation.sim.max_steps`` actions.

The localizer is fed exactly what a recorded bag gives back (depth in millimetre steps; odometry
as the body-frame delta between consecutive integrated odometry poses), so replaying an episode's
bag (:func:`replay_estimates`) reproduces the estimates logged online.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from itertools import permutations
from pathlib import Path

import numpy as np

from rnr.config import BagsConfig, NavigationConfig
from rnr.io.bags import BagFrame, read_jackal_bag, write_jackal_bag
from rnr.localization.api import Localizer
from rnr.localization.pose import body_delta
from rnr.navigation.actions import Action
from rnr.navigation.navigator import GoalNotFound, Navigator
from rnr.navigation.sim import SimRobot, camera_pose

START_STAMP_NS = 1_700_000_000_000_000_000
STEP_PERIOD_NS = 500_000_000
"""Episode frames are stamped 0.5 s apart (one action each)."""


@dataclass
class EpisodeResult:
    """What one episode did: verdict, reason, the true and estimated tracks, timings."""

    env: str
    method: str
    start: str
    goal: str
    success: bool
    reason: str
    """``success``, ``stopped_far``, ``collision``, ``step_limit``, ``goal_not_found`` (with the navigator's reason)."""
    steps: int
    final_error_m: float
    truth: np.ndarray
    """[T, 3] true planar poses at each observed frame."""
    estimates: np.ndarray
    """[T, 3] the localizer's estimates at those frames."""
    actions: list[str]
    loc_ms: list[float]
    goal_estimate: np.ndarray | None
    goal_error_m: float
    events: list[dict] = field(default_factory=list)
    goal_ms: float = math.nan
    """Milliseconds ``Navigator.set_goal`` took to locate the goal image (refusals included)."""

    def summary(self) -> dict:
        """JSON-ready record (tracks rounded to the millimetre)."""
        return {"env": self.env, "method": self.method, "start": self.start, "goal": self.goal,
                "success": self.success, "reason": self.reason, "steps": self.steps,
                "final_error_m": round(self.final_error_m, 4), "goal_error_m": round(self.goal_error_m, 4),
                "loc_ms_median": round(float(np.median(self.loc_ms)), 3) if self.loc_ms else None,
                "goal_ms": round(self.goal_ms, 3),
                "truth": np.round(self.truth, 4).tolist(), "estimates": np.round(self.estimates, 4).tolist(),
                "goal_estimate": None if self.goal_estimate is None else np.round(self.goal_estimate, 4).tolist(),
                "actions": self.actions,
                "events": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in e.items()}
                           for e in self.events]}


def landmark_pairs(names: list[str]) -> list[tuple[str, str]]:
    """Every ordered pair of distinct landmarks (20 for 5, 12 for 4), in a fixed order."""
    return list(permutations(names, 2))


def _as_recorded(depth: np.ndarray) -> np.ndarray:
    """Depth as a 16UC1 bag gives it back: millimetre steps, 0 where invalid, float32 metres."""
    mm = np.rint(np.clip(np.nan_to_num(depth, nan=0.0, posinf=0.0, neginf=0.0), 0, 65.535) * 1000.0)
    return (mm.astype(np.uint16).astype(np.float32) / 1000.0)


def run_episode(robot: SimRobot, navigator: Navigator, env: str, method: str, start: str, goal: str,
                cfg: NavigationConfig, on_frame: Callable[[BagFrame, np.ndarray], None] | None = None) -> EpisodeResult:
    """Drive from landmark ``start`` to the goal image of landmark ``goal``; ``on_frame(frame, estimate)``
    is called with every observed frame (for recording) and the estimate made on it."""
    scene = robot.scene
    goal_pose = scene.landmark(goal).pose
    robot.reset(scene.landmark(start).pose)
    navigator.reset()
    goal_rgb, goal_depth = robot.goal_image(goal)
    truth, estimates, actions, loc_ms = [], [], [], []
    goal_est, reason = None, None
    t_goal = time.perf_counter()
    try:
        goal_est = navigator.set_goal(goal_rgb, _as_recorded(goal_depth), robot.tilt)
    except GoalNotFound as err:
        reason = f"goal_not_found:{err.reason}"
    goal_ms = (time.perf_counter() - t_goal) * 1000.0
    origin = robot.pose.copy()
    odo_prev, delta = None, None
    action = Action.STOP
    while reason is None:
        odo = body_delta(origin, robot.odometry_pose)  # odometry in the odom frame anchored at the start
        delta = None if odo_prev is None else body_delta(odo_prev, odo)
        odo_prev = odo
        rgb, depth = robot.observe()
        depth = _as_recorded(depth)
        t0 = time.perf_counter()
        action = navigator.act(rgb, depth, delta, robot.tilt)
        est = navigator.last_estimate
        loc_ms.append(est.ms if math.isfinite(est.ms) else (time.perf_counter() - t0) * 1000.0)
        truth.append(robot.pose.copy())
        estimates.append(est.xya)
        actions.append(action.name)
        if on_frame is not None:
            stamp = START_STAMP_NS + len(truth) * STEP_PERIOD_NS
            on_frame(BagFrame(stamp, rgb, depth, robot.K, odo, robot.T_wc), est.xya)
        if action == Action.STOP:
            break
        if len(actions) >= cfg.sim.max_steps:
            reason = "step_limit"
            break
        result = robot.step(action)
        if result.collided:
            reason = "collision"
            break
    error = float(np.hypot(*(robot.pose[:2] - goal_pose[:2])))
    if reason is None:
        reason = "success" if error < cfg.sim.success_m else "stopped_far"
    goal_error = math.nan if goal_est is None else float(np.hypot(*(goal_est[:2] - goal_pose[:2])))
    return EpisodeResult(env=env, method=method, start=start, goal=goal, success=reason == "success", reason=reason,
                         steps=len(actions), final_error_m=error, truth=np.array(truth).reshape(-1, 3),
                         estimates=np.array(estimates).reshape(-1, 3), actions=actions, loc_ms=loc_ms,
                         goal_estimate=goal_est, goal_error_m=goal_error, events=list(navigator.events),
                         goal_ms=goal_ms)


class EpisodeRecorder:
    """Collects an episode's frames and writes them as a Jackal bag (rosbag2, MCAP) plus the online estimates."""

    def __init__(self):
        self.frames: list[BagFrame] = []
        self.estimates: list[np.ndarray] = []

    def __call__(self, frame: BagFrame, estimate: np.ndarray) -> None:
        self.frames.append(frame)
        self.estimates.append(np.asarray(estimate, np.float64))

    def write(self, path: Path, cfg: BagsConfig, tilt) -> dict:
        """Write ``path`` (a rosbag2 folder); the mount goes on tf_static."""
        return write_jackal_bag(path, iter(self.frames), cfg, T_base_camera=camera_pose(np.zeros(3), tilt))


def bag_odometry_deltas(frames: list[BagFrame]) -> Iterator[np.ndarray | None]:
    """Body-frame odometry between consecutive frames of a bag (None before the first)."""
    prev = None
    for f in frames:
        yield None if prev is None else body_delta(prev, f.odometry)
        prev = f.odometry


def replay_estimates(path: Path | str, cfg: BagsConfig, localizer: Localizer, tilt,
                     starts: dict[int, np.ndarray] | None = None) -> np.ndarray:
    """Feed a recorded bag's frames and odometry through ``localizer`` -> estimates [T, 3].  ``starts``: frame
    index -> the pose (x, y, alpha) an episode's ``start_check`` found there (:func:`start_poses`); the
    localizer is reset around it before that frame, which then moves it by nothing, as online."""
    frames = read_jackal_bag(path, cfg)
    starts = dict(starts or {})
    localizer.reset(starts.get(0))
    deltas = bag_odometry_deltas(frames)
    out = []
    for i, (f, d) in enumerate(zip(frames, deltas, strict=True)):
        if i in starts:
            if i > 0:
                localizer.reset(starts[i])
            d = None
        out.append(localizer.step(f.rgb, f.depth, d, tilt).xya)
    return np.array(out).reshape(-1, 3)


def start_poses(events: list[dict]) -> dict[int, np.ndarray]:
    """Frame index -> (x, y, alpha) [3] of the ``start_check`` events that found the start (for replay)."""
    return {int(e["step"]): np.array([e["x"], e["y"], e["yaw"]]) for e in events
            if e.get("kind") == "start_check" and e.get("found")}
