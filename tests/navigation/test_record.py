"""The recorded mapping drive: a collision-free coverage drive, a readable bag whose odometry drifts
only as configured, the environment's ground truth beside it, and the bag turned into resized frames."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rnr.config import Config
from rnr.data.synthetic import make_scene
from rnr.io.bags import read_jackal_bag, read_mount
from rnr.localization.pose import body_delta, planar_pose
from rnr.navigation.record import bag_to_scene_frames, coverage_drive, drive_clearance, frame_poses, record_mapping_run
from rnr.navigation.sim import SimRobot, footprint_collides
from tests.conftest import nav_config


def _cfg(frames: int = 24) -> Config:
    cfg = Config()
    cfg.navigation = nav_config(cfg.navigation, mapping_frames=frames, mapping_grid_m=3.0)
    return cfg


def test_coverage_drive_is_safe_and_covers_the_floor():
    cfg = _cfg()
    scene = make_scene(cfg.synthetic, 0, "laboratory")
    drive = coverage_drive(scene, cfg)
    assert np.allclose(drive[0], scene.landmarks[0].pose)
    assert scene.is_free(drive[:, :2], drive_clearance(cfg) - 0.05).all()
    robot = cfg.navigation.robot
    assert not footprint_collides(scene.layout, drive, robot.robot_length, robot.robot_width).any()
    steps = np.linalg.norm(np.diff(drive[:, :2], axis=0), axis=1)
    assert steps.max() < 0.1  # dense: consecutive poses are close
    for m in scene.landmarks:  # the drive passes near every landmark
        assert np.linalg.norm(drive[:, :2] - [m.x, m.y], axis=1).min() < 2.0
    poses = frame_poses(drive, 50)
    assert poses.shape == (50, 3) and np.allclose(poses[0], drive[0]) and np.allclose(poses[-1], drive[-1])


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    cfg = _cfg()
    out = tmp_path_factory.mktemp("bags") / "corridor_mapping"
    return cfg, out, record_mapping_run("corridor", cfg, 0, out)


def test_record_writes_bag_and_ground_truth(recorded):
    cfg, out, info = recorded
    assert info["frames"] == 24 and (out / "bag" / "metadata.yaml").exists()
    frames = read_jackal_bag(out / "bag", cfg.bags)
    assert len(frames) == 24 and frames[0].rgb.shape == (117, 156, 3)  # the Kinect at f = 128, uncropped
    assert np.allclose(np.diag(frames[0].K)[:2], 128.0)
    stamps = np.array([f.stamp_ns for f in frames])
    assert np.allclose(np.diff(stamps), 1e9 / cfg.navigation.sim.mapping_rate_hz, atol=1)
    truth = planar_pose(np.stack([f.T_wc for f in frames]))
    start = truth[0]
    odo = np.stack([f.odometry for f in frames])
    assert np.allclose(odo[0], 0)
    assert np.abs(odo - body_delta(start, truth)).max() > 0.01  # the wheel odometry drifts
    env = json.loads((out / "environment.json").read_text())
    assert [m["name"] for m in env["landmarks"]] == [m.name for m in make_scene(cfg.synthetic, 0, "corridor").landmarks]
    occ = np.array([[c == "1" for c in row] for row in env["occupancy"]["rows"]])
    assert occ.shape == tuple(env["occupancy"]["shape"]) and 0.2 < occ.mean() < 0.8
    mount = read_mount(out / "bag", cfg.bags)
    assert np.isclose(mount[2, 3], cfg.navigation.robot.camera_height)


def test_bag_to_scene_frames_matches_the_navigation_camera(recorded):
    cfg, out, _ = recorded
    frames = read_jackal_bag(out / "bag", cfg.bags)
    scene_frames = bag_to_scene_frames(frames, cfg.resize, "corridor", map_fraction=0.25)
    assert scene_frames.rgb.shape == (24, 113, 152, 3) and scene_frames.depth.dtype == np.uint16
    assert len(scene_frames.map_frames) == 6
    assert np.allclose(scene_frames.poses, np.stack([f.T_wc for f in frames]), atol=1e-3)
    robot = SimRobot(make_scene(cfg.synthetic, 0, "corridor"), cfg.navigation, 0)  # navigation's camera
    assert robot.size == (152, 113) and np.allclose(robot.K, scene_frames.K, atol=1e-9)
    rgb, _ = robot.render(planar_pose(frames[5].T_wc))
    assert np.abs(rgb.astype(int) - scene_frames.rgb[5]).mean() < 2.0


def test_odometry_without_drift_is_the_true_motion(tmp_path):
    cfg = _cfg(12)
    cfg.navigation = nav_config(cfg.navigation, odometry_drift=0.0)
    record_mapping_run("laboratory", cfg, 1, tmp_path / "lab")
    frames = read_jackal_bag(tmp_path / "lab" / "bag", cfg.bags)
    truth = planar_pose(np.stack([f.T_wc for f in frames]))
    odo = np.stack([f.odometry for f in frames])
    diff = odo - body_delta(truth[0], truth)
    diff[:, 2] = (diff[:, 2] + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(diff).max() < 1e-9


def test_bag_frames_build_a_map_with_existing_code(recorded):
    import torch

    from rnr.evaluation.recon import build_scene_map
    from rnr.model import RNRMapModel, Variant

    cfg, out, _ = recorded
    torch.manual_seed(0)
    torch.set_num_threads(1)
    scene_frames = bag_to_scene_frames(read_jackal_bag(out / "bag", cfg.bags), cfg.resize, "corridor",
                                       map_fraction=0.25)
    model = RNRMapModel(cfg.model, Variant(weight=True, pe=True)).eval()
    with torch.no_grad():
        gmap, _ = build_scene_map(model, scene_frames, cfg)
    assert (gmap.N > 0).sum() > 20  # the corridor's floor cells observed
