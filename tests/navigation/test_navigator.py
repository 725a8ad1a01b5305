"""The navigator in closed loop with a planar point robot: it reaches the goal round an obstacle and stops
within ``stop_m`` without leaving the safe region; it refuses goals it cannot find or reach; it replans
on a jump of the pose estimate.

The "localizer" here reports the robot's true pose (the planner and the action choice are under test,
not localization); the robot loop applies the real action semantics of ``NavigationConfig``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rnr.localization.api import Estimate
from rnr.localization.pose import apply_delta, body_delta
from rnr.navigation.actions import Action
from rnr.navigation.navigator import GoalNotFound, Navigator
from rnr.navigation.occupancy import FREE, OCCUPIED, OccupancyMap
from tests.conftest import nav_config

CFG = nav_config(look_around_steps=0)  # the look-around has its own test
RGB, DEPTH = np.zeros((4, 4, 3), np.uint8), np.ones((4, 4), np.float32)


class TruePose:
    """Reports ``pose`` (x, y, alpha) [3] plus an optional ``offset`` [3]; counts its steps."""

    def __init__(self, pose, converged=True):
        self.pose, self.offset, self.calls, self.resets = np.asarray(pose, float), np.zeros(3), 0, 0
        self.converged = converged

    def reset(self, initial=None):
        self.resets += 1

    def step(self, rgb, depth, odometry_delta, tilt=None):
        self.calls += 1
        x, y, a = self.pose + self.offset
        return Estimate(x, y, a, converged=self.converged)


def room_with_wall(split: bool = False) -> OccupancyMap:
    """6 m x 4 m at 0.05 m, walled, with a wall from y = 0 to 2.75 m at x = 2.5 .. 3.5 (to the top if ``split``)."""
    s = np.full((120, 80), FREE, np.uint8)
    s[:2] = s[-2:] = OCCUPIED
    s[:, :2] = s[:, -2:] = OCCUPIED
    s[50:70, : 80 if split else 55] = OCCUPIED
    return OccupancyMap(s, (0.0, 0.0), 0.05)


def navigator(occ, goal, confidence=0.9, start=(1.0, 1.0, -math.pi / 2)):
    loc = TruePose(start)
    nav = Navigator(loc, occ, CFG, lambda rgb, depth, tilt: (np.asarray(goal, float), confidence))
    return nav, loc


def drive(nav: Navigator, loc: TruePose, max_steps: int = 300):
    """The kinematic loop: real action amounts, odometry from the true motion; returns the poses and actions."""
    poses, actions, previous = [loc.pose.copy()], [], None
    for _ in range(max_steps):
        odometry = None if previous is None else body_delta(previous, loc.pose)
        action = nav.act(RGB, DEPTH, odometry)
        actions.append(action)
        if action == Action.STOP:
            break
        previous = loc.pose.copy()
        turn = math.radians(CFG.robot.turn_deg)
        step = {Action.FORWARD: (CFG.robot.forward_m, 0.0, 0.0), Action.LEFT: (0.0, 0.0, turn),
                Action.RIGHT: (0.0, 0.0, -math.radians(CFG.robot.turn_deg))}[action]
        loc.pose = apply_delta(loc.pose, np.array(step))
        poses.append(loc.pose.copy())
    return np.array(poses), actions


def test_drives_round_the_wall_to_the_goal_and_stops_within_stop_m_inside_the_safe_region():
    occ = room_with_wall()
    goal = np.array([5.0, 1.0, 0.0])
    nav, loc = navigator(occ, goal)
    nav.set_goal(RGB, DEPTH, start=loc.pose)
    poses, actions = drive(nav, loc)
    assert actions[-1] == Action.STOP and nav.status == "stopped"
    assert np.hypot(*(poses[-1, :2] - goal[:2])) < CFG.planner.stop_m
    assert len(actions) < 120 and actions.count(Action.FORWARD) >= 18  # ~6 m of path round the wall
    # every forward step stays on safe cells (sampled along the motion)
    for a, b in zip(poses[:-1], poses[1:], strict=True):
        for t in np.linspace(0, 1, 11):
            u, v = occ.world_to_cell(a[:2] + t * (b[:2] - a[:2]))
            assert nav.safe[u, v], f"unsafe cell at {a[:2] + t * (b[:2] - a[:2])}"
    assert poses[:, 1].max() > 2.75 + 0.3  # it went round the top of the wall
    reasons = [e["reason"] for e in nav.events if e["kind"] == "replan"]
    assert reasons[0] == "start" and reasons.count("local_goal") >= 3 and "jump" not in reasons
    assert nav.path_world.shape[1] == 2 and nav.last_estimate is not None and math.isfinite(nav.decision_ms)
    assert nav.act(RGB, DEPTH, np.zeros(3)) == Action.STOP  # it stays stopped


def test_turns_towards_the_local_goal_before_moving():
    nav, loc = navigator(room_with_wall(), (2.0, 1.0, 0.0), start=(1.0, 1.0, math.pi / 2))
    nav.set_goal(RGB, DEPTH)
    assert nav.act(RGB, DEPTH, None) == Action.RIGHT  # goal at -90 degrees
    loc.pose = np.array([1.0, 1.0, -math.pi / 2])
    assert nav.act(RGB, DEPTH, np.zeros(3)) == Action.LEFT
    loc.pose = np.array([1.0, 1.0, math.radians(4.0)])  # within half a turn step
    assert nav.act(RGB, DEPTH, np.zeros(3)) == Action.FORWARD


def test_stops_at_once_when_the_target_is_within_stop_m():
    nav, loc = navigator(room_with_wall(), (1.2, 1.1, 0.0))
    nav.set_goal(RGB, DEPTH)
    assert nav.act(RGB, DEPTH, None) == Action.STOP
    assert nav.events[-1]["kind"] == "stop" and nav.events[-1]["target_m"] < CFG.planner.stop_m


def test_an_unconverged_estimate_at_the_target_turns_to_settle_before_it_stops():
    nav, loc = navigator(room_with_wall(), (1.2, 1.1, 0.0))
    nav.set_goal(RGB, DEPTH)
    loc.converged = False
    full_turn = round(360 / CFG.robot.turn_deg)
    assert [nav.act(RGB, DEPTH, None) for _ in range(3)] == [Action.LEFT] * 3
    assert [e["kind"] for e in nav.events].count("settle") == 1 and nav.status == "navigating"
    loc.converged = True  # it settles: stop at once
    assert nav.act(RGB, DEPTH, None) == Action.STOP and nav.events[-1]["converged"]
    # never settling: one full turn, then it stops anyway and says so
    nav.reset()
    loc.converged = False
    actions = [nav.act(RGB, DEPTH, None) for _ in range(full_turn + 1)]
    assert actions == [Action.LEFT] * full_turn + [Action.STOP] and not nav.events[-1]["converged"]
    # without the gate it stops on the unconverged estimate
    gate_off = Navigator(loc, room_with_wall(), nav_config(CFG, stop_requires_converged=False),
                         lambda rgb, depth, tilt: (np.array([1.2, 1.1, 0.0]), 0.9))
    gate_off.set_goal(RGB, DEPTH)
    assert gate_off.act(RGB, DEPTH, None) == Action.STOP


def test_goal_not_found_on_low_confidence_and_no_goal_set():
    nav, _ = navigator(room_with_wall(), (5.0, 1.0, 0.0), confidence=0.5 * CFG.planner.goal_min_confidence)
    with pytest.raises(GoalNotFound, match="goal_min_confidence") as e:
        nav.set_goal(RGB, DEPTH)
    assert e.value.reason == "low_confidence" and nav.target is None
    with pytest.raises(ValueError, match="before set_goal"):
        nav.act(RGB, DEPTH, None)
    nav, _ = navigator(room_with_wall(), (5.0, 1.0, 0.0), confidence=float("nan"))
    with pytest.raises(GoalNotFound):
        nav.set_goal(RGB, DEPTH)


def test_goal_not_found_without_a_safe_path_or_inside_an_obstacle():
    nav, loc = navigator(room_with_wall(split=True), (5.0, 1.0, 0.0))
    with pytest.raises(GoalNotFound, match="no safe path") as e:
        nav.set_goal(RGB, DEPTH, start=loc.pose)
    assert e.value.reason == "no_path"
    nav, loc = navigator(room_with_wall(), (3.0, 1.0, 0.0))  # in the middle of the wall, 0.5 m from its side
    with pytest.raises(GoalNotFound, match="snap_m") as e:
        nav.set_goal(RGB, DEPTH, start=loc.pose)
    assert e.value.reason == "unsafe_goal"


def test_a_goal_near_a_wall_snaps_into_the_safe_region_and_stops_there():
    occ = room_with_wall()
    nav, loc = navigator(occ, (2.3, 1.0, 0.0))  # 0.2 m from the wall: inside the inflated margin
    nav.set_goal(RGB, DEPTH, start=loc.pose)
    assert 0.1 < nav.events[-1]["snapped_m"] <= CFG.planner.snap_m
    poses, actions = drive(nav, loc)
    assert actions[-1] == Action.STOP
    assert np.hypot(*(poses[-1, :2] - nav.goal_xy)) < CFG.planner.stop_m


def test_replans_when_the_estimate_jumps_but_not_for_the_robots_own_motion():
    nav, loc = navigator(room_with_wall(), (5.0, 1.0, 0.0))
    nav.set_goal(RGB, DEPTH)
    drive(nav, loc, max_steps=20)
    reasons = [e["reason"] for e in nav.events if e["kind"] == "replan"]
    assert "jump" not in reasons
    loc.offset = np.array([0.0, 2.0 * CFG.planner.replan_jump_m, 0.0])
    nav.act(RGB, DEPTH, np.zeros(3))
    replan = [e for e in nav.events if e["kind"] == "replan"][-1]
    assert replan["reason"] == "jump" and replan["step"] == nav.steps
    assert replan["y"] == pytest.approx(loc.pose[1] + 2.0 * CFG.planner.replan_jump_m)
    # the path now starts where the estimate is
    assert np.hypot(*(nav.path_world[0] - (loc.pose[:2] + loc.offset[:2]))) < 0.1


def test_with_no_path_from_the_estimate_it_looks_around_then_stops():
    occ = room_with_wall()
    nav, loc = navigator(occ, (5.0, 1.0, 0.0), start=(3.0, 1.0, 0.0))  # estimate inside the wall
    nav.set_goal(RGB, DEPTH)
    actions = [nav.act(RGB, DEPTH, None if k == 0 else np.zeros(3)) for k in range(40)]
    turns = math.ceil(360 / CFG.robot.turn_deg)
    assert actions[:turns] == [Action.LEFT] * turns and actions[turns] == Action.STOP
    assert nav.status == "no_path" and nav.path_world is None


def test_reset_resets_the_localizer_and_keeps_the_goal():
    nav, loc = navigator(room_with_wall(), (5.0, 1.0, 0.0))
    nav.set_goal(RGB, DEPTH)
    nav.act(RGB, DEPTH, None)
    nav.reset(np.array([1.0, 1.0, 0.0]))
    assert loc.resets == 1 and nav.last_estimate is None and nav.path_world is None and nav.events == []
    assert nav.target is not None and nav.status == "navigating"


def test_a_start_inside_the_margin_drives_out_without_nearing_the_wall():
    occ = room_with_wall()
    nav, loc = navigator(occ, (5.0, 1.0, 0.0), start=(1.0, 0.3, math.pi))  # 0.2 m from the bottom wall
    nav.set_goal(RGB, DEPTH, start=loc.pose)
    poses, actions = drive(nav, loc)
    assert actions[-1] == Action.STOP and np.hypot(*(poses[-1, :2] - (5.0, 1.0))) < CFG.planner.stop_m
    cells = occ.world_to_cell(poses[:, :2])
    clearance = nav.clearance[cells[:, 0], cells[:, 1]]
    assert clearance.min() >= clearance[0] - 1e-9


def test_an_episode_starts_with_a_full_turn_in_place_then_drives_to_the_goal():
    cfg = nav_config(look_around_steps=36)
    loc = TruePose((1.0, 1.0, -math.pi / 2))
    goal = np.array([2.0, 1.0, 0.0])
    nav = Navigator(loc, room_with_wall(), cfg, lambda rgb, depth, tilt: (goal, 0.9))
    nav.set_goal(RGB, DEPTH)
    actions = []
    for _ in range(36):
        actions.append(nav.act(RGB, DEPTH, None))
        loc.pose = apply_delta(loc.pose, np.array([0.0, 0.0, math.radians(cfg.robot.turn_deg)]))
    assert actions == [Action.LEFT] * 36 and nav.path_world is None
    assert [e["kind"] for e in nav.events].count("look_around") == 1
    np.testing.assert_allclose(loc.pose[2] % (2 * math.pi), 1.5 * math.pi, atol=1e-9)  # back where it started
    assert nav.act(RGB, DEPTH, np.zeros(3)) in (Action.LEFT, Action.RIGHT, Action.FORWARD)
    assert nav.path_world is not None  # it plans only after the turn
    nav.reset()
    assert nav.act(RGB, DEPTH, None) == Action.LEFT  # a new episode looks around again


def test_a_locator_that_locates_starts_sets_the_filters_start_from_the_first_frame():
    class Checked:
        """Finds the goal image at (5, 1) and the first frame at (1, 1); refuses what it is told to."""

        locates_start, min_confidence = True, 0.5

        def __init__(self, start_result):
            self.calls, self.start_result = 0, start_result

        def __call__(self, rgb, depth, tilt):
            self.calls += 1
            if self.calls == 1:
                return np.array([5.0, 1.0, 0.0]), 0.9
            if isinstance(self.start_result, GoalNotFound):
                raise self.start_result
            return np.asarray(self.start_result, float), 0.9

    class Recording(TruePose):
        def reset(self, initial=None):
            super().reset(initial)
            self.initial = initial

    for result, found in (((1.0, 1.1, -1.5), True), (GoalNotFound("two places", "ambiguous"), False)):
        loc = Recording((1.0, 1.0, -math.pi / 2))
        locate = Checked(result)
        nav = Navigator(loc, room_with_wall(), CFG, locate)
        nav.set_goal(RGB, DEPTH)
        nav.act(RGB, DEPTH, None)
        nav.act(RGB, DEPTH, np.zeros(3))
        assert locate.calls == 2  # the goal, then the first frame only
        event = [e for e in nav.events if e["kind"] == "start_check"]
        assert len(event) == 1 and event[0]["found"] is found
        if found:
            assert loc.resets == 1 and np.allclose(loc.initial, result) and event[0]["x"] == 1.0
        else:
            assert loc.resets == 0 and event[0]["reason"] == "ambiguous"
    # not found: tried again every start_check_every look-around steps (0: never), and no more once found
    for every, checks in ((3, [0, 3, 6]), (0, [0])):
        loc = Recording((1.0, 1.0, -math.pi / 2))
        locate = Checked(GoalNotFound("two places", "ambiguous"))
        cfg = nav_config(CFG, start_check_every=every, look_around_steps=36)
        nav = Navigator(loc, room_with_wall(), cfg, locate)
        nav.set_goal(RGB, DEPTH)
        for _ in range(8):
            nav.act(RGB, DEPTH, np.zeros(3) if nav.steps else None)
        assert [e["step"] for e in nav.events if e["kind"] == "start_check"] == checks and loc.resets == 0
    loc = Recording((1.0, 1.0, -math.pi / 2))
    locate = Checked((1.0, 1.1, -1.5))
    nav = Navigator(loc, room_with_wall(), nav_config(CFG, start_check_every=3, look_around_steps=36), locate)
    nav.set_goal(RGB, DEPTH)
    for _ in range(8):
        nav.act(RGB, DEPTH, np.zeros(3) if nav.steps else None)
    assert locate.calls == 2 and loc.resets == 1
    # off by the param, or for a locator that does not locate starts (the paper's heatmap peak)
    for cfg, checked in ((nav_config(CFG, start_check=False), True), (CFG, False)):
        loc = Recording((1.0, 1.0, -math.pi / 2))
        locate = Checked((1.0, 1.1, -1.5))
        locate.locates_start = checked
        nav = Navigator(loc, room_with_wall(), cfg, locate)
        nav.set_goal(RGB, DEPTH)
        nav.act(RGB, DEPTH, None)
        assert locate.calls == 1 and loc.resets == 0 and not [e for e in nav.events if e["kind"] == "start_check"]
