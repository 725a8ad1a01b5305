"""The HoloLens office recorded as a robot's ROS 2 bag: a few real frames round trip through the bag (raw colour
and 16UC1 depth exact, JPEG colour close, depth at another resolution with its own camera), the odometry lies in
the floor plane and drifts as configured."""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from rnr.config import Config
from rnr.data.scannet import open_scene
from rnr.io.bags import read_jackal_bag, read_mount
from rnr.localization.pose import body_delta
from rnr.navigation.scene_to_bag import odometry_drift, record_scene_bag, wheel_odometry
from tests.conftest import SHARED

SCENE = SHARED / "fixtures" / "hololens_office" / "export" / "hololens_office"
FRAMES = 8


def _cfg(**record) -> Config:
    cfg = Config()
    cfg.real_bag.record = dataclasses.replace(cfg.real_bag.record, max_frames=FRAMES, **record)
    return cfg


@pytest.fixture(scope="module")
def scene():
    if not SCENE.is_dir():
        pytest.fail(f"the shared fixtures are missing: expected {SCENE} beside the clone")
    return open_scene(SCENE.parent, SCENE.name)


def _quiet(**record) -> Config:
    """Odometry without drift or noise."""
    return _cfg(odometry_scale_error=0.0, odometry_yaw_drift_deg_per_m=0.0, odometry_noise_xy=0.0,
                odometry_noise_yaw_deg=0.0, **record)


def test_raw_colour_and_16uc1_depth_round_trip_exactly(scene, tmp_path):
    cfg = _quiet(colour="bgr8", depth_encoding="16UC1", depth_scale=1.0)
    cfg.real_bag.topics = dataclasses.replace(cfg.real_bag.topics, rgb_topic="/camera/color/image_raw",
                                              depth_topic="/camera/aligned_depth_to_color/image_raw",
                                              depth_camera_info_topic="")
    run = record_scene_bag(cfg, SCENE, tmp_path / "bag")
    assert run["frames"] == FRAMES and run["left_out"] == 0 and run["depth_size"] == [540, 360]
    frames = read_jackal_bag(tmp_path / "bag", cfg.real_bag.topics)
    assert len(frames) == FRAMES
    for k, f in enumerate(frames):
        i = scene.frame_ids[k]
        assert np.array_equal(f.rgb, scene.read_color(i))
        assert np.array_equal(np.rint(f.depth * 1000).astype(np.uint16), scene.read_depth(i))
        assert np.array_equal(f.K, scene.intrinsics.K_color) and f.K_depth is None
        T = scene.read_pose(i)  # the scene's own (y-up) world; its rotations are stored to 6 decimals
        assert np.array_equal(f.T_wc[:3, 3], T[:3, 3]) and np.abs(f.T_wc[:3, :3] - T[:3, :3]).max() < 1e-5
    assert np.diff([f.stamp_ns for f in frames]).tolist() == [100_000_000] * (FRAMES - 1)  # 10 Hz
    mount = read_mount(tmp_path / "bag", cfg.real_bag.topics)
    assert 1.5 < mount[2, 3] < 1.8  # the camera's height above the floor: a walking person's head


def test_jpeg_colour_and_depth_at_half_resolution(scene, tmp_path):
    cfg = _quiet(colour="jpeg", depth_encoding="32FC1", depth_scale=0.5)
    record_scene_bag(cfg, SCENE, tmp_path / "bag")
    frames = read_jackal_bag(tmp_path / "bag", cfg.real_bag.topics)
    Kc = scene.intrinsics.K_color
    for k, f in enumerate(frames):
        i = scene.frame_ids[k]
        colour = scene.read_color(i).astype(np.float64)
        mse = np.mean((f.rgb.astype(np.float64) - colour) ** 2)
        assert 10 * math.log10(255 ** 2 / mse) > 35  # re-encoded at quality 90: close, not exact
        want = cv2.resize(scene.read_depth(i).astype(np.float32) / 1000, (270, 180), interpolation=cv2.INTER_NEAREST)
        assert f.depth.shape == (180, 270) and np.array_equal(f.depth, want)
        np.testing.assert_allclose(f.K_depth[[0, 1], [0, 1]], Kc[[0, 1], [0, 1]] / 2)
        np.testing.assert_allclose(f.K_depth[:2, 2], (Kc[:2, 2] + 0.5) / 2 - 0.5)
    assert len({tuple(f.rgb.shape) for f in frames}) == 1


def test_the_odometry_is_the_motion_in_the_floor_plane(tmp_path):
    cfg = _quiet(colour="bgr8", depth_scale=1.0)
    run = record_scene_bag(cfg, SCENE, tmp_path / "bag")
    frames = read_jackal_bag(tmp_path / "bag", cfg.real_bag.topics)
    up = np.asarray(run["gravity"]["up"])
    assert up[1] > math.cos(math.radians(2))  # estimated from the depth: the fixture's world is y-up
    odo = np.stack([f.odometry for f in frames])
    assert np.array_equal(odo[0], np.zeros(3))  # the odom frame starts at the first frame
    step = np.linalg.norm(np.diff(odo[:, :2], axis=0), axis=1)
    xz = np.stack([f.T_wc[[0, 2], 3] for f in frames])  # the camera's motion across the y-up world's floor
    np.testing.assert_allclose(step, np.linalg.norm(np.diff(xz, axis=0), axis=1), atol=2e-3)
    assert run["odometry"]["end_error_m"] < 1e-6 and run["odometry"]["end_error_deg"] < 1e-6


def test_odometry_drift_statistics():
    cfg = Config().real_bag.record
    n, step = 801, 0.05  # 40 m straight ahead
    truth = np.stack([np.arange(n) * step, np.zeros(n), np.zeros(n)], 1)
    drift_only = dataclasses.replace(cfg, odometry_noise_xy=0.0, odometry_noise_yaw_deg=0.0)
    odo = wheel_odometry(truth, drift_only, np.random.default_rng(0))
    d = body_delta(odo[:-1], odo[1:])
    np.testing.assert_allclose(d[:, 0], step * (1 + cfg.odometry_scale_error))
    np.testing.assert_allclose(d[:, 2], math.radians(cfg.odometry_yaw_drift_deg_per_m) * step)
    assert math.degrees(odo[-1, 2]) == pytest.approx(cfg.odometry_yaw_drift_deg_per_m * 40.0, rel=1e-6)
    noisy = wheel_odometry(truth, cfg, np.random.default_rng(0))
    residual = body_delta(noisy[:-1], noisy[1:]) - d
    assert np.std(residual[:, 0]) == pytest.approx(cfg.odometry_noise_xy, rel=0.1)
    assert np.std(residual[:, 1]) == pytest.approx(cfg.odometry_noise_xy, rel=0.1)
    assert math.degrees(np.std(residual[:, 2])) == pytest.approx(cfg.odometry_noise_yaw_deg, rel=0.1)
    assert abs(residual.mean(0)).max() < 3 * cfg.odometry_noise_xy / math.sqrt(n)
    assert np.array_equal(noisy, wheel_odometry(truth, cfg, np.random.default_rng(0)))  # seeded
    stats = odometry_drift(noisy, truth)
    assert stats["travel_m"] == pytest.approx(40.0) and stats["end_error_deg"] > 20  # 1 deg per metre, 40 m
    assert stats["error_per_m"] == pytest.approx(stats["end_error_m"] / 40.0)
