"""The simulated Jackal: exact footprint collisions, actions, actuation noise and odometry drift,
the Kinect-like camera at the f=128 size and goal images."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rnr.config import SyntheticConfig
from rnr.data.synthetic import make_scene
from rnr.localization.pose import camera_tilt, planar_pose, wrap_angle
from rnr.navigation.actions import Action
from rnr.navigation.sim import SimRobot, footprint_collides, footprint_collides_sampled
from tests.conftest import nav_config

CFG = nav_config()
EXACT = nav_config(CFG, actuation_noise_xy=0.0, actuation_noise_yaw_deg=0.0, odometry_drift=0.0)


@pytest.fixture(scope="module")
def lab():
    return make_scene(SyntheticConfig(), 0, "laboratory")


def test_footprint_exact_equals_sampled_reference(lab):
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = lab.layout.bounds
    n = 100
    poses = np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.uniform(-np.pi, np.pi, n)])
    L, W = CFG.robot.robot_length, CFG.robot.robot_width
    exact = footprint_collides(lab.layout, poses, L, W)
    # away from grazing contact (the reference samples every 2 cm), both must agree
    sure = exact == footprint_collides(lab.layout, poses, L - 0.05, W - 0.05)
    sure &= exact == footprint_collides(lab.layout, poses, L + 0.05, W + 0.05)
    assert sure.sum() > 70 and 0.1 < exact.mean() < 0.9
    for p, e in zip(poses[sure], exact[sure], strict=True):
        assert footprint_collides_sampled(lab.layout, p, L, W, step=0.02) == e


def test_actions_move_exactly_without_noise(lab):
    robot = SimRobot(lab, EXACT, 0)
    start = lab.landmarks[0].pose
    robot.reset(start)
    r = robot.step(Action.LEFT)
    assert not r.collided and np.allclose(r.odometry_delta, [0, 0, math.radians(10)])
    assert np.isclose(robot.pose[2], wrap_angle(start[2] + math.radians(10)))
    robot.step(Action.RIGHT)
    r = robot.step(Action.FORWARD)
    assert np.allclose(r.odometry_delta, [0.25, 0, 0])
    assert np.allclose(robot.pose[:2], start[:2] + 0.25 * np.array([math.cos(start[2]), math.sin(start[2])]))
    before = robot.pose.copy()
    assert np.allclose(robot.step(Action.STOP).odometry_delta, 0) and np.allclose(robot.pose, before)
    assert np.allclose(robot.odometry_pose, robot.pose)
    T = robot.T_wc
    assert np.allclose(planar_pose(T), robot.pose) and math.isclose(camera_tilt(T).height, CFG.robot.camera_height)


def test_actuation_noise_and_odometry_drift(lab):
    cfg = nav_config(CFG, odometry_drift=0.05)
    robot = SimRobot(lab, cfg, 1)
    m = lab.landmarks[0]
    robot.reset(m.pose)
    turns, reported = [], []
    for _ in range(200):
        before = robot.pose[2]
        r = robot.step(Action.LEFT)
        turns.append(float(wrap_angle(robot.pose[2] - before)))
        reported.append(r.odometry_delta[2])
    turns, reported = np.array(turns), np.array(reported)
    assert abs(np.degrees(turns).std() - CFG.sim.actuation_noise_yaw_deg) < 0.3
    assert abs(np.degrees(turns).mean() - CFG.robot.turn_deg) < 0.3
    assert abs((reported / turns - 1).std() - 0.05) < 0.01
    again = SimRobot(lab, cfg, 1)
    again.reset(m.pose)
    assert np.isclose(again.step(Action.LEFT).odometry_delta[2], reported[0])


def test_collision_stops_at_the_last_free_pose_and_ends_the_episode(lab):
    robot = SimRobot(lab, EXACT, 0)
    m = lab.landmarks[0]  # faces the wall with the sofa, about 1 m away
    robot.reset(m.pose)
    for _ in range(40):
        r = robot.step(Action.FORWARD)
        if r.collided:
            break
    assert r.collided and not robot.collides(robot.pose)
    assert r.odometry_delta[0] < 0.25
    with pytest.raises(RuntimeError, match="collided"):
        robot.step(Action.LEFT)
    with pytest.raises(ValueError, match="collides"):
        robot.reset((0.1, 0.1, 0.0))


def test_camera_at_the_f128_size_and_goal_images(lab):
    robot = SimRobot(lab, CFG, 0)
    assert robot.size == (152, 113) and np.allclose(np.diag(robot.K)[:2], 128.0)
    m = lab.landmarks[2]
    robot.reset(m.pose)
    rgb, depth = robot.observe()
    assert rgb.shape == (113, 152, 3) and rgb.dtype == np.uint8 and depth.dtype == np.float32
    valid = depth[depth > 0]
    assert valid.size > 0.5 * depth.size and valid.min() >= CFG.sim.depth_min_m and valid.max() <= CFG.sim.depth_max_m
    goal_rgb, goal_depth = robot.goal_image(m.name)
    assert np.array_equal(goal_rgb, rgb)  # the same view; depth noise of its own
    other = SimRobot(lab, CFG, 0)
    assert np.array_equal(other.goal_image(m)[1], goal_depth)
    assert not np.array_equal(SimRobot(lab, CFG, 1).goal_image(m)[1], goal_depth)
    full = SimRobot(lab, CFG, 0, focal=CFG.sim.kinect_fx, crop=0)
    assert full.size == (640, 480)


def test_the_robot_drives_under_a_table_top_but_not_through_its_own_height(lab):
    """A table top whose underside is above ``robot_height`` does not collide; a taller robot hits it."""
    tops = [o for o in lab.layout.obstacles if o.kind == "box" and o.lo[2] >= CFG.robot.robot_height]
    assert tops, "the laboratory has table tops above the robot"
    top = tops[0]
    pose = np.array([*top.centre, 0.0])
    assert footprint_collides(lab.layout, pose, CFG.robot.robot_length, CFG.robot.robot_width)  # any height counts
    low = lab.layout.below(CFG.robot.robot_height)
    assert len(low.obstacles) < len(lab.layout.obstacles)
    assert all(o.lo[2] < CFG.robot.robot_height for o in low.obstacles)
    robot = SimRobot(lab, CFG, 0)
    # under the top (when no lower obstacle stands there): free for the 0.6 m robot, blocked for a 0.8 m one
    if not footprint_collides(low, pose, CFG.robot.robot_length, CFG.robot.robot_width):
        assert not robot.collides(pose)
        tall = SimRobot(lab, nav_config(CFG, robot_height=top.lo[2] + 0.05), 0)
        assert tall.collides(pose)
    # the exact test still equals the sampled reference on the layout the robot meets
    rng = np.random.default_rng(1)
    x0, y0, x1, y1 = lab.layout.bounds
    poses = np.column_stack([rng.uniform(x0, x1, 60), rng.uniform(y0, y1, 60), rng.uniform(-np.pi, np.pi, 60)])
    L, W = CFG.robot.robot_length, CFG.robot.robot_width
    exact = footprint_collides(low, poses, L, W)
    sure = (exact == footprint_collides(low, poses, L - 0.05, W - 0.05)) & \
        (exact == footprint_collides(low, poses, L + 0.05, W + 0.05))
    for p, e in zip(poses[sure], exact[sure], strict=True):
        assert footprint_collides_sampled(low, p, L, W, step=0.02) == e
