"""Up direction and floor height: on the real fixture, on it tilted, and on ray-cast rooms."""

import json
from pathlib import Path

import numpy as np
import pytest

from rnr.data.gravity import alignment_transform, estimate_floor, estimate_up, surface_samples
from rnr.data.scannet import open_scene
from rnr.errors import DataError
from rnr.geometry import is_valid_pose, transform_points

FIXTURE = Path(__file__).resolve().parents[2] / ".." / "shared" / "fixtures" / "scannet_sun3d_studyroom"
Z = np.array([0.0, 0.0, 1.0])


def _angle_deg(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def _rotation(axis, deg: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    x = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    a = np.radians(deg)
    return np.eye(3) + np.sin(a) * x + (1 - np.cos(a)) * x @ x


def _rigid(R: np.ndarray, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


@pytest.fixture(scope="module")
def fixture_frames():
    """(depths in metres, K_depth, poses, reference estimate) of the fixture's valid frames."""
    reader = open_scene(FIXTURE / "sens", "scene_sun3d_studyroom")
    ids = [i for i in reader.frame_ids if is_valid_pose(reader.read_pose(i))]
    assert len(ids) == 49
    depths = [reader.read_depth(i) / reader.intrinsics.depth_shift for i in ids]
    ref = json.loads((FIXTURE / "fixture_meta.json").read_text())["world_frame_estimate"]
    return depths, reader.intrinsics.K_depth, [reader.read_pose(i) for i in ids], ref


# ----------------------------------------------------------------------------- the real fixture

def test_fixture_up(fixture_frames):
    depths, K, poses, ref = fixture_frames
    est = estimate_up(depths, K, poses)
    assert _angle_deg(est.up, ref["up_world"]) < 3.0, est
    assert np.linalg.norm(est.up) == pytest.approx(1.0)
    assert est.support > 0.05
    assert "trajectory plane" in est.method
    assert est.trajectory_angle_deg < 15.0
    assert est.camera_angle_deg == pytest.approx(ref["angle_mean_camera_y_to_gravity_deg"], abs=3.0)


def test_fixture_floor_and_alignment(fixture_frames):
    depths, K, poses, ref = fixture_frames
    up = estimate_up(depths, K, poses).up
    floor = estimate_floor(depths, K, poses, up)
    assert floor.support > 0.5
    assert floor.camera_height_median == pytest.approx(1.5, abs=0.1)
    T = alignment_transform(up, floor.height)
    cameras = np.array([(T @ P)[2, 3] for P in poses])
    assert np.median(cameras) == pytest.approx(1.5, abs=0.1)
    # The reference's floor cluster (its p10-p90 heights along its up), near range, up-facing.
    s = surface_samples(depths, K, poses, max_range_m=3.0)
    ref_up = np.asarray(ref["up_world"]) / np.linalg.norm(ref["up_world"])
    lo, hi = ref["floor"]["cluster_p10_p90_m"]
    on_ref_floor = (s.normals @ ref_up > np.cos(np.radians(15))) & (s.points @ ref_up > lo) & (s.points @ ref_up < hi)
    assert on_ref_floor.sum() > 1000
    z = transform_points(T, s.points[on_ref_floor])[:, 2]
    assert abs(np.median(z)) < 0.1


@pytest.mark.parametrize(("axis", "deg"), [((1.0, 0.0, 0.0), 25.0), ((0.3, -1.0, 0.5), 40.0)])
def test_fixture_tilted_world(fixture_frames, axis, deg):
    """Tilting the world by a known rotation tilts the estimate by the same rotation."""
    depths, K, poses, ref = fixture_frames
    tilt = _rigid(_rotation(axis, deg), [0.3, -2.0, 1.0])
    tilted = [tilt @ P for P in poses]
    est = estimate_up(depths, K, tilted)
    assert _angle_deg(est.up, tilt[:3, :3] @ ref["up_world"]) < 3.0
    assert _angle_deg(est.up, tilt[:3, :3] @ estimate_up(depths, K, poses).up) < 0.1
    floor = estimate_floor(depths, K, tilted, est.up)
    assert floor.camera_height_median == pytest.approx(1.5, abs=0.1)


def test_fixture_single_frame_uses_camera_prior(fixture_frames):
    """Without a trajectory the start is the cameras' mean up, 30 deg off: the search still finds up."""
    depths, K, poses, ref = fixture_frames
    est = estimate_up(depths[20:21], K, poses[20:21])
    assert "camera mean up" in est.method
    assert np.isnan(est.trajectory_angle_deg)
    assert _angle_deg(est.up, ref["up_world"]) < 3.0


# ----------------------------------------------------------------------------- ray-cast rooms

ROOM_K = np.array([[285.0, 0.0, 160.0], [0.0, 285.0, 120.0], [0.0, 0.0, 1.0]])
# Horizontal and vertical planes (n, h: n . X = h) bounding a 5 x 7 x 2.6 m room, floor at z = 0.
ROOM = [(Z, 0.0), (-Z, -2.6), (np.array([1.0, 0, 0]), -2.5), (np.array([-1.0, 0, 0]), -2.5),
        (np.array([0, 1.0, 0]), -3.5), (np.array([0, -1.0, 0]), -3.5)]
TABLE = (0.75, (0.3, 1.5), (-0.6, 0.6))  # top height, x range, y range


def _camera(position, yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """z-up world, OpenCV camera looking along yaw, pitched down."""
    yaw, pitch = np.radians(yaw_deg), np.radians(pitch_deg)
    forward = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)])
    right = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    return _rigid(np.stack([right, np.cross(forward, right), forward], axis=1), position)


def _render(T_wc: np.ndarray, planes=ROOM, table=TABLE, noise_m: float = 0.002, seed: int = 0) -> np.ndarray:
    """Depth [240, 320] (camera z, metres) of the room seen from ``T_wc``, with Gaussian noise."""
    u, v = np.meshgrid(np.arange(320.0), np.arange(240.0))
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(ROOM_K).T @ T_wc[:3, :3].T
    c = T_wc[:3, 3]
    depth = np.full(u.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for n, h in planes:
            t = (h - n @ c) / (rays @ n)
            depth = np.where((t > 0) & (t < depth), t, depth)
        if table is not None:
            top, (x0, x1), (y0, y1) = table
            t = (top - c[2]) / rays[..., 2]
            x, y = c[0] + t * rays[..., 0], c[1] + t * rays[..., 1]
            hit = (t > 0) & (t < depth) & (x > x0) & (x < x1) & (y > y0) & (y < y1)
            depth = np.where(hit, t, depth)
    depth = depth + np.random.default_rng(seed).normal(0.0, noise_m, depth.shape)
    return np.where(np.isfinite(depth), depth, 0.0)


def _room_sequence(n: int = 12, pitch_deg: float = 30.0, height: float = 1.5):
    poses = [_camera([0.8 * np.cos(a), 0.8 * np.sin(a), height], np.degrees(a) + 90, pitch_deg)
             for a in np.linspace(0, 2 * np.pi, n, endpoint=False)]
    return [_render(T, seed=k) for k, T in enumerate(poses)], poses


@pytest.fixture(scope="module")
def room():
    return _room_sequence()


@pytest.mark.parametrize(("axis", "deg"), [((0.0, 0.0, 1.0), 0.0), ((1.0, 0.0, 0.0), 90.0), ((1.0, 2.0, 0.5), 35.0)])
def test_room_up_and_floor(room, axis, deg):
    depths, poses = room
    tilt = _rigid(_rotation(axis, deg), [1.0, -0.5, 2.0])
    tilted = [tilt @ P for P in poses]
    true_up = tilt[:3, :3] @ Z
    est = estimate_up(depths, ROOM_K, tilted)
    assert _angle_deg(est.up, true_up) < 0.5, est
    assert "trajectory plane" in est.method and "wall" in est.method
    assert est.camera_angle_deg < 1.0  # the cameras' pitch cancels out over a loop
    floor = estimate_floor(depths, ROOM_K, tilted, est.up)
    assert floor.height == pytest.approx(true_up @ tilt[:3, 3], abs=0.02)  # the floor z = 0, moved by the tilt
    assert floor.camera_height_median == pytest.approx(1.5, abs=0.02)
    T = alignment_transform(est.up, floor.height)
    np.testing.assert_allclose([(T @ P)[2, 3] for P in tilted], 1.5, atol=0.03)


def test_room_floor_below_table_tops():
    """A table top with 5 times as many samples as the floor: the floor is still the lowest good mode."""
    T = _camera([0.0, 0.0, 1.5], 0.0, 40.0)
    depth = _render(T, table=(0.75, (0.3, 3.0), (-0.3, 1.5)))
    s = surface_samples([depth], ROOM_K, [T], max_range_m=3.0)
    heights = s.points[s.normals @ Z > 0.96, 2]
    assert 4 < np.sum(np.abs(heights - 0.75) < 0.1) / np.sum(np.abs(heights) < 0.1) < 6
    floor = estimate_floor([depth], ROOM_K, [T], Z)
    assert floor.height == pytest.approx(0.0, abs=0.02)
    assert floor.camera_height_median == pytest.approx(1.5, abs=0.02)


def test_room_single_frame_camera_prior():
    T = _camera([0.5, 0.2, 1.4], 30.0, 35.0)
    est = estimate_up([_render(T)], ROOM_K, [T])
    assert "camera mean up" in est.method
    assert _angle_deg(est.up, Z) < 0.5


def test_corridor_one_wall_direction():
    """Two parallel walls only: they fix one component of up; a straight walk is no planar trajectory."""
    corridor = [(Z, 0.0), (-Z, -2.6), (np.array([0, 1.0, 0]), -1.2), (np.array([0, -1.0, 0]), -1.2)]
    poses = [_camera([0.4 * k, 0.0, 1.5], 0.0, 25.0) for k in range(6)]
    tilt = _rigid(_rotation((1.0, 1.0, 0.0), 20.0), [0.0, 0.0, 0.0])
    depths = [_render(P, planes=corridor, table=None, seed=k) for k, P in enumerate(poses)]
    est = estimate_up(depths, ROOM_K, [tilt @ P for P in poses])
    assert "camera mean up" in est.method and "one wall direction" in est.method
    assert _angle_deg(est.up, tilt[:3, :3] @ Z) < 0.5


def test_ramp_falls_back_to_planar_trajectory():
    """Depth of a 30 deg ramp only: its normal disagrees with a planar trajectory, which wins."""
    ramp = [(_rotation((0.0, 1.0, 0.0), 30.0) @ Z, 0.0)]
    _, poses = _room_sequence(n=8, pitch_deg=10.0)
    poses = [_rigid(P[:3, :3], P[:3, 3] * [3.0, 1.0, 1.0]) for P in poses]
    depths = [_render(P, planes=ramp, table=None, seed=k) for k, P in enumerate(poses)]
    est = estimate_up(depths, ROOM_K, poses)
    assert "using the trajectory plane" in est.method
    assert _angle_deg(est.up, Z) < 0.5


def test_no_depth_uses_the_prior():
    _, poses = _room_sequence(n=6)
    est = estimate_up([np.zeros((240, 320))] * 6, ROOM_K, poses)
    assert "no surface normals" in est.method
    assert _angle_deg(est.up, Z) < 1e-6


def test_invalid_poses_are_skipped_or_rejected(room):
    depths, poses = room
    bad = [np.full((4, 4), -np.inf)] + poses[1:]
    assert _angle_deg(estimate_up(depths, ROOM_K, bad).up, Z) < 0.5
    with pytest.raises(DataError, match="valid pose"):
        estimate_up(depths[:2], ROOM_K, bad[:1] * 2)
    with pytest.raises(DataError, match="up-facing"):
        estimate_floor([np.zeros((240, 320))], ROOM_K, poses[:1], Z)


def test_alignment_transform():
    up = np.array([-0.0851, 0.996, -0.0255])
    T = alignment_transform(up, -0.29)
    np.testing.assert_allclose(T[:3, :3] @ (up / np.linalg.norm(up)), Z, atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    on_floor = np.cross(up, [1.0, 0.0, 0.0]) * 3.0 + up / np.linalg.norm(up) * -0.29
    assert transform_points(T, on_floor)[2] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(alignment_transform(Z, 0.0), np.eye(4), atol=1e-12)
