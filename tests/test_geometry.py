"""Camera geometry, the map's cell rule (eq. 1) and minimal rotations."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rnr.geometry import backproject, is_valid_pose, point_to_cell, project, rotation_between, transform_points

K = np.array([[500.0, 0.0, 320.0], [0.0, 480.0, 240.0], [0.0, 0.0, 1.0]])


def _rotation(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    x = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * x + (1 - np.cos(angle)) * x @ x


def _pose(axis=(1.0, 2.0, 3.0), angle=0.7, t=(0.5, -1.0, 2.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _rotation(axis, angle)
    T[:3, 3] = t
    return T


def test_backproject_pixel_convention():
    depth = np.full((480, 640), 2.0)
    pts = backproject(depth, K)
    assert pts.shape == (480, 640, 3)
    np.testing.assert_allclose(pts[240, 320], [0.0, 0.0, 2.0])
    np.testing.assert_allclose(pts[240, 420], [2.0 * 100 / 500, 0.0, 2.0])  # u = column index
    np.testing.assert_allclose(pts[0, 320], [0.0, -2.0 * 240 / 480, 2.0])  # image top is camera -y


def test_project_inverts_backproject():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.5, 5.0, size=(48, 64))
    uv, z = project(backproject(depth, K), K)
    u, v = np.meshgrid(np.arange(64), np.arange(48))
    np.testing.assert_allclose(uv[..., 0], u, atol=1e-9)
    np.testing.assert_allclose(uv[..., 1], v, atol=1e-9)
    np.testing.assert_allclose(z, depth)


def test_project_behind_camera_is_nan():
    uv, z = project(np.array([[0.1, 0.2, -1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), K)
    assert np.isnan(uv[:2]).all()
    np.testing.assert_allclose(uv[2], [320.0, 240.0])
    np.testing.assert_allclose(z, [-1.0, 0.0, 1.0])


def test_transform_points_matches_homogeneous_product():
    T = _pose()
    pts = np.random.default_rng(1).normal(size=(5, 7, 3))
    hom = np.concatenate([pts, np.ones((5, 7, 1))], axis=-1) @ T.T
    np.testing.assert_allclose(transform_points(T, pts), hom[..., :3])
    np.testing.assert_allclose(transform_points(np.linalg.inv(T), transform_points(T, pts)), pts, atol=1e-12)


def test_is_valid_pose():
    assert is_valid_pose(np.eye(4))
    assert is_valid_pose(_pose())
    assert not is_valid_pose(np.full((4, 4), -np.inf))
    nan = _pose()
    nan[0, 3] = np.nan
    assert not is_valid_pose(nan)
    scaled = _pose()
    scaled[:3, :3] *= 1.1
    assert not is_valid_pose(scaled)
    mirrored = np.diag([1.0, 1.0, -1.0, 1.0])
    assert not is_valid_pose(mirrored)
    projective = np.eye(4)
    projective[3, 0] = 0.5
    assert not is_valid_pose(projective)
    assert not is_valid_pose(np.eye(3))


def test_point_to_cell_floors_relative_to_origin():
    xy = np.array([[0.0, 0.0], [0.2499, 0.25], [-0.01, -0.26], [31.99, 1.0]])
    cells = point_to_cell(xy, origin=(0.0, 0.0), cell_size=0.25)
    assert cells.dtype == np.int64
    np.testing.assert_array_equal(cells, [[0, 0], [0, 1], [-1, -2], [127, 4]])
    shifted = point_to_cell(xy + [10.0, -5.0], origin=(10.0, -5.0), cell_size=0.25)
    np.testing.assert_array_equal(shifted, cells)
    assert point_to_cell(np.zeros((2, 3, 2)), (0.0, 0.0), 1.0).shape == (2, 3, 2)


def _check_minimal_rotation(a: np.ndarray, b: np.ndarray) -> None:
    R = rotation_between(a, b)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R @ a, b, atol=1e-9)
    angle = np.arccos(np.clip(a @ b, -1, 1))
    assert np.trace(R) == pytest.approx(1 + 2 * np.cos(angle), abs=1e-9)  # rotates by that angle, no more


unit_vectors = st.lists(st.floats(-1, 1, allow_nan=False), min_size=3, max_size=3).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 1e-3)


@settings(max_examples=200, deadline=None)
@given(unit_vectors, unit_vectors)
def test_rotation_between_random(a, b):
    _check_minimal_rotation(a, b)


@pytest.mark.parametrize("a", [[0, 0, 1], [1, 0, 0], [0, 1, 0], [1, 2, 3], [-0.0851, 0.996, -0.0255]])
def test_rotation_between_parallel_and_opposite(a):
    a = np.asarray(a, dtype=np.float64)
    np.testing.assert_allclose(rotation_between(a, 3 * a), np.eye(3), atol=1e-12)
    _check_minimal_rotation(a, -a)
    _check_minimal_rotation(a, -a + 1e-6)


def test_rotation_between_axis_is_perpendicular():
    a, b = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    R = rotation_between(a, b)
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], atol=1e-12)  # a x b is fixed
