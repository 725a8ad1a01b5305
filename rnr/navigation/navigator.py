"""The navigation module of RNR-Nav (Section IV-C, Figure 3): target pose, safe path, local goal, action.

``Navigator.set_goal`` finds the target pose of a goal RGB-D image with the caller's ``locate_goal``
(in the pipeline: the correlation localizer's heatmap peak and a confidence) and refuses a goal that
matches nothing or that no safe path reaches (:class:`GoalNotFound`).  ``Navigator.act`` then, per
frame, asks the localizer for the current pose and returns one of the four actions:

* LEFT for the first ``cfg.planner.look_around_steps`` frames of an episode (a full turn in place by default): the
  start pose is unknown, and the particle filter settles far more often when it has seen all round
  before the robot commits to a path;
* STOP when the estimated distance to the target (or to the safe cell the goal snapped to) is below
  ``cfg.planner.stop_m`` and the estimate has converged (``Estimate.converged``; with
  ``cfg.planner.stop_requires_converged``):
  an unconverged particle filter's mean can sit on the target while the particles are spread along a
  corridor, so the robot first turns in place, for at most one full turn, until the estimate settles;
* the path from the estimated pose (A* on the safe region, cells near its edge dearer by
  ``cfg.planner.clearance_cost_m``, shortcut by line of sight) is (re)planned when there is none yet, when the local
  goal is reached (within 3/4 of a forward step), when the estimate jumps by more than ``cfg.planner.replan_jump_m``
  from where the last estimate and the odometry put it, or when a forward step is blocked;
* the local goal is the point ``cfg.planner.local_goal_m`` along the path, pulled back until the straight
  line from the robot to it stays on safe cells;
* LEFT / RIGHT (``cfg.robot.turn_deg``) until the heading to the local goal is within half a turn step,
  then FORWARD (``cfg.robot.forward_m``) if the whole step stays on safe cells (a robot already inside the
  inflated margin may only move where its clearance does not shrink).

When no path exists from the estimate (e.g. a global localizer not yet converged puts the robot
inside a wall) the robot turns in place to look around, for at most one full turn, then stops.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from rnr.config import NavigationConfig
from rnr.localization.api import Estimate, Localizer, check_odometry
from rnr.localization.pose import CameraTilt, apply_delta, wrap_angle
from rnr.navigation.actions import Action
from rnr.navigation.occupancy import OccupancyMap, safe_clearance, safe_radius
from rnr.navigation.planner import clearance_cost, line_of_sight, plan, segment_cells, snap_to_safe

LocateGoal = Callable[[np.ndarray, np.ndarray, "CameraTilt | None"], tuple[np.ndarray, float]]
"""``locate_goal(rgb [H, W, 3] uint8, depth [H, W] m, tilt) -> (x, y, alpha) [3], confidence``."""

_REACHED = 0.75  # a local goal within this many forward steps is reached


class GoalNotFound(RuntimeError):
    """The navigator cannot find the goal: the goal image matches nothing, or no safe path reaches it."""

    def __init__(self, message: str, reason: str, confidence: float = math.nan):
        super().__init__(message)
        self.reason = reason
        self.confidence = confidence


class Navigator:
    """Image-goal navigation on an occupancy map with a frame-by-frame localizer.

    Logging: ``last_estimate`` (:class:`Estimate`), ``path_world`` [P, 2] (the current safe path's
    waypoints, world metres) or None, ``local_goal`` [2] or None, ``target`` (x, y, alpha) [3],
    ``events`` (dicts: goal, replan with its reason and time, blocked, stop), ``status``
    (idle / navigating / stopped / no_path) and ``decision_ms`` (the last decision, localizer excluded).
    """

    def __init__(self, localizer: Localizer, occupancy: OccupancyMap, cfg: NavigationConfig,
                 locate_goal: LocateGoal):
        self.localizer, self.occupancy, self.cfg, self.locate_goal = localizer, occupancy, cfg, locate_goal
        self.radius = safe_radius(cfg)
        self.clearance = safe_clearance(occupancy, cfg)
        """[U, V] metres from each free cell to the nearest blocking cell (0 if not free)."""
        self.safe = self.clearance > self.radius
        """[U, V] bool: the safe region the planner and the forward check keep to."""
        self.cost = clearance_cost(self.clearance, self.radius, cfg.planner.clearance_cost_m)
        """[U, V] >= 1: planning cost per cell, dearer near the safe region's edge."""
        self._snap_cells = cfg.planner.snap_m / occupancy.resolution
        self._turn = math.radians(cfg.robot.turn_deg)
        self._full_turn = math.ceil(2 * math.pi / self._turn - 1e-9)
        self.target: np.ndarray | None = None
        self.goal_xy: np.ndarray | None = None
        self.goal_confidence = math.nan
        self._clear_track()

    def _clear_track(self) -> None:
        self.last_estimate: Estimate | None = None
        self.path_world: np.ndarray | None = None
        self.local_goal: np.ndarray | None = None
        self.events: list[dict] = []
        self.status = "idle"
        self.steps = 0
        self.decision_ms = math.nan
        self._heading: float | None = None  # a committed heading while getting round a blocked step
        self._no_path_steps = 0
        self._looked = 0  # look-around steps taken
        self._settling = 0  # turns taken at the target waiting for the estimate to converge
        self._start_found = False  # a start check has placed the localizer

    def reset(self, initial: np.ndarray | None = None) -> None:
        """Start a new episode: reset the localizer (``initial`` (x, y, alpha) [3] if known) and forget the
        track and plan; the goal set by :meth:`set_goal` is kept."""
        self.localizer.reset(initial)
        self._clear_track()
        if self.target is not None:
            self.status = "navigating"

    # ------------------------------------------------------------------ goal

    def set_goal(self, goal_rgb: np.ndarray, goal_depth: np.ndarray, tilt: CameraTilt | None = None,
                 start: np.ndarray | None = None) -> np.ndarray:
        """Locate the goal image and make its pose the target; returns the target (x, y, alpha) [3].

        Raises :class:`GoalNotFound` when ``locate_goal``'s confidence is below its ``min_confidence``
        attribute (default ``cfg.planner.goal_min_confidence``),
        when the target is farther than ``cfg.planner.snap_m`` from the safe region, or when no safe path leads
        there from ``start`` (x, y, alpha) [3] (default: the last estimate, if any).
        """
        xya, confidence = self.locate_goal(goal_rgb, goal_depth, tilt)
        min_confidence, confidence_param = self._confidence_threshold()
        xya = np.asarray(xya, dtype=np.float64)
        confidence = float(confidence)
        if xya.shape != (3,) or not np.isfinite(xya).all():
            raise ValueError(f"locate_goal must return a finite (x, y, alpha) [3], got {xya.tolist()}")
        if not confidence >= min_confidence:
            raise GoalNotFound(f"goal image not found in the map: confidence {confidence:.3g} is below "
                               f"{confidence_param} = {min_confidence}",
                               "low_confidence", confidence)
        goal_cell = snap_to_safe(self.safe, tuple(self.occupancy.world_to_cell(xya[:2])), self._snap_cells)
        if goal_cell is None:
            raise GoalNotFound(f"goal at ({xya[0]:.2f}, {xya[1]:.2f}) is farther than navigation.planner.snap_m = "
                               f"{self.cfg.planner.snap_m} m from the safe region", "unsafe_goal", confidence)
        goal_xy = self.occupancy.cell_to_world(goal_cell)
        if start is None and self.last_estimate is not None:
            start = self.last_estimate.xya
        if start is not None:
            start = np.asarray(start, dtype=np.float64)
            cells = plan(self.safe, tuple(self.occupancy.world_to_cell(start[:2])), goal_cell, self._snap_cells,
                         cost=self.cost)
            if cells is None:
                raise GoalNotFound(f"no safe path from ({start[0]:.2f}, {start[1]:.2f}) to the goal at "
                                   f"({xya[0]:.2f}, {xya[1]:.2f})", "no_path", confidence)
        self.target, self.goal_xy, self.goal_confidence = xya, goal_xy, confidence
        self.path_world, self.local_goal, self._heading = None, None, None
        self.status = "navigating"
        self.events.append({"step": self.steps, "kind": "goal", "x": float(xya[0]), "y": float(xya[1]),
                            "yaw": float(xya[2]), "confidence": confidence,
                            "snapped_m": float(np.linalg.norm(goal_xy - xya[:2]))})
        return xya

    # ------------------------------------------------------------------ acting

    def act(self, rgb: np.ndarray, depth: np.ndarray, odometry_delta: np.ndarray | None,
            tilt: CameraTilt | None = None) -> Action:
        """Localize on one frame (``rgb`` [H, W, 3] uint8, ``depth`` [H, W] m, body-frame ``odometry_delta``
        [3] since the last frame or None) and return the next action."""
        if self.target is None:
            raise ValueError("Navigator.act called before set_goal")
        odometry_delta = check_odometry(odometry_delta)
        step_delta = odometry_delta
        if self._checks_start() and self._check_start(rgb, depth, tilt):
            step_delta = None  # the localizer now starts at this frame's pose: nothing to move it by
        estimate = self.localizer.step(rgb, depth, step_delta, tilt)
        return self.decide(estimate, odometry_delta)

    def _checks_start(self) -> bool:
        """Whether this frame gets a start check: the first frame, then (while none has found the start) every
        ``start_check_every`` look-around steps; only for a ``locate_goal`` that ``locates_start``."""
        checks_start = self.cfg.goal_check.start_check and getattr(self.locate_goal, "locates_start", False)
        if not checks_start or self._start_found:
            return False
        if self.steps == 0:
            return self.last_estimate is None
        every = self.cfg.goal_check.start_check_every
        return every > 0 and self._looked < self.cfg.planner.look_around_steps and self.steps % every == 0

    def _check_start(self, rgb: np.ndarray, depth: np.ndarray, tilt: CameraTilt | None) -> bool:
        """Locate this frame as a goal image is located; when found, the localizer starts around that pose
        (an event ``start_check`` says where, or why not: then the filter goes on from its own heatmap).
        Returns whether it was found."""
        t0 = time.perf_counter()
        event: dict = {"step": self.steps, "kind": "start_check"}
        try:
            xya, confidence = self.locate_goal(rgb, depth, tilt)
        except GoalNotFound as err:
            event.update(found=False, reason=err.reason)
        else:
            if not float(confidence) >= self._confidence_threshold()[0]:
                event.update(found=False, reason="low_confidence")
            else:
                xya = np.asarray(xya, dtype=np.float64)
                self.localizer.reset(xya)
                self._start_found = True
                event.update(found=True, x=float(xya[0]), y=float(xya[1]), yaw=float(xya[2]),
                             confidence=float(confidence))
        event["ms"] = 1e3 * (time.perf_counter() - t0)
        self.events.append(event)
        return bool(event.get("found"))

    def _confidence_threshold(self) -> tuple[float, str]:
        """(the confidence ``locate_goal`` must reach, the param that sets it): its own, or ``goal_min_confidence``."""
        return (getattr(self.locate_goal, "min_confidence", self.cfg.planner.goal_min_confidence),
                getattr(self.locate_goal, "confidence_param", "navigation.planner.goal_min_confidence"))

    def decide(self, estimate: Estimate, odometry_delta: np.ndarray | None = None) -> Action:
        """The navigation module alone: the action for a pose ``estimate`` (``odometry_delta`` [3] is the
        motion since the previous estimate, used to tell a jump of the estimate from the robot's own motion)."""
        if self.target is None:
            raise ValueError("Navigator.decide called before set_goal")
        t0 = time.perf_counter()
        pose = estimate.xya
        if not np.isfinite(pose).all():
            raise ValueError(f"pose estimate is not finite: {pose.tolist()}")
        odometry_delta = check_odometry(odometry_delta)
        previous, self.last_estimate = self.last_estimate, estimate
        self.steps += 1
        reason = None
        if previous is not None and self.path_world is not None:
            predicted = previous.xya if odometry_delta is None else apply_delta(previous.xya, odometry_delta)
            jump = float(np.hypot(*(pose[:2] - predicted[:2])))
            if jump > self.cfg.planner.replan_jump_m:
                reason = "jump"
        if self.status == "stopped":
            action = Action.STOP
        elif self._looked < self.cfg.planner.look_around_steps:
            self._looked += 1
            if self._looked == 1:
                self.events.append({"step": self.steps, "kind": "look_around",
                                    "steps": self.cfg.planner.look_around_steps})
            action = Action.LEFT
        elif (min(np.hypot(*(pose[:2] - self.target[:2])), np.hypot(*(pose[:2] - self.goal_xy)))
              < self.cfg.planner.stop_m):
            if self.cfg.planner.stop_requires_converged and not estimate.converged and self._settling < self._full_turn:
                self._settling += 1  # at the target by an unsettled estimate: look round until it settles
                if self._settling == 1:
                    self.events.append({"step": self.steps, "kind": "settle", "x": float(pose[0]), "y": float(pose[1])})
                action = Action.LEFT
            else:
                self.status = "stopped"
                self.events.append({"step": self.steps, "kind": "stop", "x": float(pose[0]), "y": float(pose[1]),
                                    "target_m": float(np.hypot(*(pose[:2] - self.target[:2]))),
                                    "converged": bool(estimate.converged)})
                action = Action.STOP
        else:
            action = self._follow(pose, reason)
        self.decision_ms = 1e3 * (time.perf_counter() - t0)
        return action

    def _follow(self, pose: np.ndarray, reason: str | None) -> Action:
        """Replan if needed, then turn towards the local goal or step forward."""
        if self.path_world is None:
            reason = reason or "start"
        elif np.hypot(*(pose[:2] - self.local_goal)) < _REACHED * self.cfg.robot.forward_m:
            reason = reason or "local_goal"
        if reason is not None:
            self._replan(pose, reason)
        if self.path_world is None:
            self._no_path_steps += 1
            if self._no_path_steps > self._full_turn:
                self.status = "no_path"
                self.events.append({"step": self.steps, "kind": "stop", "reason": "no_path",
                                    "x": float(pose[0]), "y": float(pose[1])})
                return Action.STOP
            return Action.LEFT  # look around: the estimate may settle into the safe region
        self._no_path_steps = 0
        turn = self._turn_towards(pose)
        if turn is not None:
            return turn
        if self._forward_ok(pose, pose[2]):
            return Action.FORWARD
        self.events.append({"step": self.steps, "kind": "blocked", "x": float(pose[0]), "y": float(pose[1])})
        self._replan(pose, "blocked")
        if self.path_world is None:
            return Action.LEFT
        turn = self._turn_towards(pose)
        if turn is not None:
            return turn
        if self._forward_ok(pose, pose[2]):
            return Action.FORWARD
        # still blocked: commit to the nearest heading with a clear step, on the local goal's side first
        err = self._heading_error(pose, self._goal_heading(pose))
        first = 1.0 if err >= 0 else -1.0
        for k in range(1, math.ceil(math.pi / self._turn) + 1):
            for side in (first, -first):
                heading = float(wrap_angle(pose[2] + side * k * self._turn))
                if self._forward_ok(pose, heading):
                    self._heading = heading
                    return Action.LEFT if side > 0 else Action.RIGHT
        self.events.append({"step": self.steps, "kind": "stuck", "x": float(pose[0]), "y": float(pose[1])})
        return Action.LEFT

    def _goal_heading(self, pose: np.ndarray) -> float:
        d = self.local_goal - pose[:2]
        return math.atan2(d[1], d[0])

    @staticmethod
    def _heading_error(pose: np.ndarray, heading: float) -> float:
        return float(wrap_angle(heading - pose[2]))

    def _turn_towards(self, pose: np.ndarray) -> Action | None:
        """LEFT / RIGHT while the committed heading (else the local goal's) is more than half a turn away."""
        heading = self._heading if self._heading is not None else self._goal_heading(pose)
        err = self._heading_error(pose, heading)
        if abs(err) > 0.5 * self._turn + 1e-9:
            return Action.LEFT if err > 0 else Action.RIGHT
        self._heading = None
        return None

    def _grid_point(self, xy: np.ndarray) -> np.ndarray:
        return (np.asarray(xy, dtype=np.float64) - np.asarray(self.occupancy.origin_xy)) / self.occupancy.resolution

    def _forward_ok(self, pose: np.ndarray, heading: float) -> bool:
        """Whether a forward step from ``pose`` along ``heading`` stays on safe cells (from inside the margin:
        never nearer to a blocking cell than now, and ending on a free cell)."""
        a = pose[:2]
        b = a + self.cfg.robot.forward_m * np.array([math.cos(heading), math.sin(heading)])
        cells = segment_cells(self._grid_point(a), self._grid_point(b))
        inside = self.occupancy.contains(cells)
        if not inside.all():
            return False
        u, v = cells[:, 0], cells[:, 1]
        if self.safe[u[0], v[0]]:
            return bool(self.safe[u, v].all())
        return bool((self.clearance[u, v] >= self.clearance[u[0], v[0]]).all() and self.clearance[u[-1], v[-1]] > 0)

    def _replan(self, pose: np.ndarray, reason: str) -> None:
        """A safe path from the estimated pose to the goal, and its local goal."""
        t0 = time.perf_counter()
        occ = self.occupancy
        cells = plan(self.safe, tuple(occ.world_to_cell(pose[:2])), tuple(occ.world_to_cell(self.goal_xy)),
                     self._snap_cells, cost=self.cost)
        self._heading = None
        if cells is None:
            self.path_world, self.local_goal = None, None
        else:
            self.path_world = occ.cell_to_world(np.asarray(cells))
            self.local_goal = self._pick_local_goal(pose[:2])
        length = math.nan if cells is None else float(np.linalg.norm(np.diff(self.path_world, axis=0), axis=1).sum())
        self.events.append({"step": self.steps, "kind": "replan", "reason": reason, "ok": cells is not None,
                            "x": float(pose[0]), "y": float(pose[1]), "path_m": length,
                            "ms": 1e3 * (time.perf_counter() - t0)})

    def _pick_local_goal(self, xy: np.ndarray) -> np.ndarray:
        """The point ``cfg.planner.local_goal_m`` along ``path_world``, pulled back along the path until the robot at
        ``xy`` sees it along safe cells; if it sees none, the farthest such point seen from the path's first
        cell (the robot's own cell or the one it snapped to: shortcut segments are visible from there)."""
        path = self.path_world
        if len(path) == 1:
            return path[0]
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        points = []
        for s in np.arange(min(self.cfg.planner.local_goal_m, arc[-1]), 0.0, -0.5 * self.occupancy.resolution):
            k = min(int(np.searchsorted(arc, s, side="right")) - 1, len(seg) - 1)
            points.append(path[k] + (s - arc[k]) / max(seg[k], 1e-12) * (path[k + 1] - path[k]))
        for origin in (xy, path[0]):
            here = self._grid_point(origin)
            for point in points:
                if line_of_sight(self.safe, here, self._grid_point(point)):
                    return point
        return path[1]
