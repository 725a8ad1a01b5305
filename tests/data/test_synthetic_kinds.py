"""The RNR-Nav synthetic environments (kinds laboratory and corridor) and the untouched kind random."""

from __future__ import annotations

import hashlib
import importlib.metadata
import itertools
import json

import numpy as np
import pytest
from scipy import ndimage

from rnr.config import SyntheticConfig
from rnr.data.synthetic import _rng, intrinsics_matrix, make_scene, make_trajectory, poses_from_angles

SMALL = SyntheticConfig(width=160, height=120, fx=144.4, fy=144.4, cx=79.7, cy=60.7, frames_per_scene=20)
# recorded before the new kinds were added: the first frame (rgb, depth), the 20 poses and the metadata of
# make_scene(SMALL, 7) must never change, since cached pipeline outputs depend on kind "random"
# The frame's bytes also depend on the installed image libraries (textures come from scikit-image's
# bundled images through cv2.resize): one hash per installation seen.  A new installation that fails
# here only on the frame should be checked (same code, other library versions) and its hash added.
RANDOM_FRAME_SHA256 = {
    "4e13dce88e6679fce5ecb7258d3891ad55e0a3dbed23c2bad65373a89adca689",  # the installations up to 2026-12-16
    # opencv-python-headless 5.1.0.95, scikit-image 0.26.0, numpy 2.4.6 (2026-12-17)
    "1c804bd7ed05435888eaf4d9f0f6e5f4ea08599f7fa631194460c59dfed838cb",
}
RANDOM_META_SHA256 = "fa29411207f44e3ec7a49c223d72317c7cd76057b9f3904815d7b15edd46bf04"
ROBOT_INFLATE = 0.434  # Jackal circumscribed radius 0.334 m + the planner's 0.1 m safety margin


def test_random_kind_bit_identical():
    scene = make_scene(SMALL, 7)
    poses = make_trajectory(scene, SMALL, _rng(7, "trajectory"))
    rgb, depth = scene.render(poses[0], intrinsics_matrix(SMALL), SMALL.width, SMALL.height)
    again = scene.render(poses[0], intrinsics_matrix(SMALL), SMALL.width, SMALL.height)
    assert np.array_equal(again[0], rgb) and np.array_equal(again[1], depth)
    frame = hashlib.sha256(rgb.tobytes() + depth.tobytes() + poses.tobytes()).hexdigest()
    versions = {m: importlib.metadata.version(m) for m in ("opencv-python-headless", "scikit-image", "numpy")}
    assert frame in RANDOM_FRAME_SHA256, f"kind random's first frame changed ({frame}) with {versions}"
    meta = json.dumps(scene.metadata(), sort_keys=True).encode()
    assert hashlib.sha256(meta).hexdigest() == RANDOM_META_SHA256
    assert scene.landmarks == () and "landmarks" not in scene.metadata()


@pytest.mark.parametrize("kind,count", [("laboratory", 5), ("corridor", 4)])
def test_landmarks_free_apart_and_connected(kind, count):
    scene = make_scene(SMALL, 3, kind)
    assert len(scene.landmarks) == count and len({m.name for m in scene.landmarks}) == count
    xy = np.array([[m.x, m.y] for m in scene.landmarks])
    assert scene.is_free(xy, 0.6).all()
    assert min(np.linalg.norm(a - b) for a, b in itertools.combinations(xy, 2)) >= 2.3
    occ, (x0, y0) = scene.occupancy_grid(0.05, ROBOT_INFLATE)
    labels, _ = ndimage.label(~occ)
    cells = {labels[int((x - x0) / 0.05), int((y - y0) / 0.05)] for x, y in xy}
    assert len(cells) == 1 and 0 not in cells  # one free region joins every landmark
    meta = scene.metadata()["landmarks"]
    assert [m["name"] for m in meta] == [m.name for m in scene.landmarks]
    assert scene.landmark(scene.landmarks[1].name) == scene.landmarks[1]
    with pytest.raises(ValueError, match="no landmark"):
        scene.landmark("nowhere")


def test_environment_shapes_and_determinism():
    lab, corridor = make_scene(SMALL, 0, "laboratory"), make_scene(SMALL, 0, "corridor")
    x0, y0, x1, y1 = lab.layout.bounds
    assert len(lab.layout.rooms) == 1 and 7.5 <= x1 - x0 <= 8.6 and 9.5 <= y1 - y0 <= 10.6
    widths = [min(r.x1 - r.x0, r.y1 - r.y0) for r in corridor.layout.rooms]
    lengths = [max(r.x1 - r.x0, r.y1 - r.y0) for r in corridor.layout.rooms]
    assert all(2.2 <= w <= 2.4 for w in widths) and sum(lengths) >= 19
    assert len(lab.layout.obstacles) > 10 * len(corridor.layout.obstacles)  # rich vs monotonous
    again = make_scene(SMALL, 0, "laboratory")
    assert json.dumps(again.metadata()) == json.dumps(lab.metadata())
    assert json.dumps(make_scene(SMALL, 1, "laboratory").metadata()) != json.dumps(lab.metadata())


@pytest.mark.parametrize("kind", ["laboratory", "corridor"])
def test_landmark_views_render(kind):
    scene = make_scene(SMALL, 0, kind)
    K = np.array([[128.0, 0, 75.5], [0, 128.0, 55.5], [0, 0, 1]])
    for m in scene.landmarks:
        T = poses_from_angles(np.array([[m.x, m.y, 0.45]]), np.array([m.yaw]), np.zeros(1), np.zeros(1))[0]
        rgb, depth = scene.render(T, K, 152, 113)
        assert rgb.shape == (113, 152, 3) and (depth > 0).mean() > 0.99
        assert rgb.std() > 5  # something to see


def test_environment_trajectory_for_export():
    """The environments also work with the ScanNet-like camera walk (generate_scene)."""
    scene = make_scene(SMALL, 0, "corridor")
    poses = make_trajectory(scene, SMALL, _rng(0, "trajectory"))
    assert poses.shape == (20, 4, 4) and scene.is_free(poses[:, :2, 3], 0.2).all()
