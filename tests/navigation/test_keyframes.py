"""The keyframe check: the vectorised photometric share equals its loop reference; it tells apart two places
that geometry cannot (a plain wall shifted along itself, two identical boxes of different colours); and a
checked goal locator picks the right box, and refuses a goal image of a box the mapping drive never saw."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from rnr.localization.heatmap import Heatmap
from rnr.localization.pose import CameraTilt, pose_matrix
from rnr.navigation.keyframes import KeyframeAppearance, goal_points, photometric_share_reference
from rnr.navigation.methods import CheckedGoal
from rnr.navigation.navigator import GoalNotFound
from tests.conftest import nav_config
from tests.navigation.conftest import HeatmapOnly, K, symmetric_room

CFG = nav_config(look_around_steps=0, goal_search=False)
"""The heatmap's candidates only (the scan search's case is the last part of the checked-goal test)."""
TILT = CameraTilt(0.45, 0.0, 0.0)
H, W = 113, 152
GREY, RED, BLUE, GREEN = (128, 128, 128), (200, 40, 40), (40, 40, 200), (40, 200, 40)


def room(box_colours: tuple[tuple[int, int, int], tuple[int, int, int]]) -> list[tuple[np.ndarray, np.ndarray, tuple]]:
    """symmetric_room() in 3D: 6 m x 4 m, walls 2.5 m high with a stripe pattern along x, two 1 m boxes (1 m
    high) at (1.5, 2) and (4.5, 2) in ``box_colours``; [(lo [3], hi [3], colour or None = striped)]."""
    walls = [((-0.1, -0.1, 0.0), (6.1, 0.0, 2.5)), ((-0.1, 4.0, 0.0), (6.1, 4.1, 2.5)),
             ((-0.1, -0.1, 0.0), (0.0, 4.1, 2.5)), ((6.0, -0.1, 0.0), (6.1, 4.1, 2.5))]
    boxes = [(lo, hi, None) for lo, hi in walls]
    boxes.append(((-0.1, -0.1, -0.1), (6.1, 4.1, 0.0), GREY))
    boxes.append(((1.0, 1.5, 0.0), (2.0, 2.5, 1.0), box_colours[0]))
    boxes.append(((4.0, 1.5, 0.0), (5.0, 2.5, 1.0), box_colours[1]))
    return [(np.array(lo), np.array(hi), c) for lo, hi, c in boxes]


def render(scene, xya) -> tuple[np.ndarray, np.ndarray]:
    """Ray-cast RGB [H, W, 3] uint8 and z-depth [H, W] metres of ``scene`` from planar pose ``xya``."""
    T = pose_matrix(np.asarray(xya, dtype=np.float64), TILT)
    v, u = np.mgrid[0:H, 0:W]
    rays = np.stack([(u + 0.5 - K[0, 2]) / K[0, 0], (v + 0.5 - K[1, 2]) / K[1, 1], np.ones((H, W))], -1)
    d = rays.reshape(-1, 3) @ T[:3, :3].T  # world directions whose camera z is 1: t is the z-depth
    o = T[:3, 3]
    best = np.full(len(d), np.inf)
    colour = np.zeros((len(d), 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        for lo, hi, c in scene:
            t1, t2 = (lo - o) / d, (hi - o) / d
            t_near = np.nanmax(np.minimum(t1, t2), 1)
            t_far = np.nanmin(np.maximum(t1, t2), 1)
            hit = (t_far >= t_near) & (t_near > 1e-6) & (t_near < best)
            best[hit] = t_near[hit]
            if c is None:  # a wall: 0.5 m stripes along x and y
                p = o + d[hit] * t_near[hit, None]
                stripe = (np.floor(p[:, 0] / 0.5) + np.floor(p[:, 1] / 0.5)) % 3
                colour[hit] = np.array([[90, 90, 90], [170, 150, 110], [110, 160, 170]])[stripe.astype(int)]
            else:
                colour[hit] = c
    depth = np.where(np.isfinite(best), best, 0.0).reshape(H, W).astype(np.float32)
    return colour.reshape(H, W, 3).astype(np.uint8), depth


KEYFRAME_POSES = [(1.5, 0.5, math.pi / 2), (4.5, 0.5, math.pi / 2), (3.0, 3.5, -math.pi / 2), (0.5, 3.5, 0.0),
                  (5.5, 0.5, math.pi), (3.0, 0.6, math.pi / 2), (3.0, 1.0, 0.0), (3.0, 1.0, math.pi)]


def keyframes(scene) -> KeyframeAppearance:
    frames = [render(scene, p) for p in KEYFRAME_POSES]
    poses = pose_matrix(np.array(KEYFRAME_POSES), TILT)
    return KeyframeAppearance(np.stack([f[0] for f in frames]), np.stack([f[1] for f in frames]), poses, K, CFG)


@pytest.fixture(scope="module")
def red_blue():
    scene = room((RED, BLUE))
    return scene, keyframes(scene)


def test_vectorised_share_equals_the_loop_reference(red_blue):
    scene, kf = red_blue
    rgb, depth = render(scene, (1.5, 0.5, math.pi / 2))
    points = goal_points(rgb, depth, K, TILT, CFG)
    assert 100 < len(points) <= CFG.goal_check.goal_photo_points
    poses = np.array([[1.5, 0.5, math.pi / 2], [1.6, 0.55, 1.5], [4.5, 0.5, math.pi / 2], [3.0, 2.0, 0.3]])
    fast = kf.share(poses, points, TILT)
    slow = np.array([photometric_share_reference(kf, p, points, TILT) for p in poses])
    # a point exactly on a pixel border may round the other way in the two summation orders: one point at most
    assert np.abs(fast - slow).max() <= 1.0 / len(points) + 1e-12
    assert fast[0] > 0.95 and fast[2] < 0.05


def test_the_share_tells_apart_what_geometry_cannot(red_blue):
    scene, kf = red_blue
    rgb, depth = render(scene, (3.0, 3.5, -math.pi / 2))  # the striped wall and the room between the boxes
    points = goal_points(rgb, depth, K, TILT, CFG)
    # floor points are left out; everything kept is above goal_photo_min_height
    T0 = pose_matrix(np.zeros(3), TILT)
    assert (points.camera @ T0[2, :3] + T0[2, 3] > CFG.goal_check.goal_photo_min_height).all()
    at_truth, shifted = kf.share(np.array([[3.0, 3.5, -math.pi / 2], [3.5, 3.5, -math.pi / 2]]), points, TILT)
    assert at_truth > 0.95 and shifted < 0.6  # 0.5 m along the wall: the same geometry, other stripes
    # a goal from a room whose boxes have other colours is confirmed far less at its own pose
    green = room((GREEN, GREEN))
    rgb_g, depth_g = render(green, (1.5, 0.5, math.pi / 2))
    assert kf.share(np.array([[1.5, 0.5, math.pi / 2]]), goal_points(rgb_g, depth_g, K, TILT, CFG), TILT)[0] < 0.2


def two_box_heatmap() -> Heatmap:
    lp = torch.full((36, 24, 16), -math.inf)
    lp[9, 6, 1], lp[9, 18, 1] = -1.1, -1.0  # in front of either box, facing +y; the blue one slightly stronger
    return Heatmap(lp, (0.0, 0.0), 0.25)


def test_a_checked_goal_with_keyframes_picks_the_box_it_saw_and_refuses_a_foreign_one(red_blue):
    scene, kf = red_blue
    rgb, depth = render(scene, (1.5, 0.5, math.pi / 2))  # the goal image shows the red box ...
    depth = np.where((rgb == RED).all(-1), depth, 0.0)  # ... its depth only that box's face: both boxes' geometry
    geometric = CheckedGoal(HeatmapOnly(two_box_heatmap()), symmetric_room(), K, CFG)
    with pytest.raises(GoalNotFound) as err:
        geometric(rgb, depth, TILT)
    assert err.value.reason == "ambiguous"  # geometry alone cannot tell the boxes apart
    locate = CheckedGoal(HeatmapOnly(two_box_heatmap()), symmetric_room(), K, CFG, kf)
    assert locate.confidence_param == "navigation.goal_check.goal_min_photo"
    xya, share = locate(rgb, depth, TILT)
    assert abs(xya[0] - 1.5) < 0.3 and abs(xya[1] - 0.5) < 0.6 and share > 0.9
    assert locate.last.margin >= CFG.goal_check.goal_min_margin
    assert locate.last.photo[locate.last.chosen] == share and np.nanmin(locate.last.photo) < 0.1
    # a green box the mapping drive never saw: refused, naming the param, instead of driven to
    rgb_g, depth_g = render(room((GREEN, GREEN)), (1.5, 0.5, math.pi / 2))
    depth_g = np.where((rgb_g == GREEN).all(-1), depth_g, 0.0)
    with pytest.raises(GoalNotFound, match="goal_min_photo") as err:
        locate(rgb_g, depth_g, TILT)
    assert err.value.reason == "no_match" and err.value.confidence < CFG.goal_check.goal_min_photo
    # with the scan search the candidates cover the whole room: the red box's four faces look alike, so the
    # goal may be found before any of them, but never before the blue box
    search = CheckedGoal(HeatmapOnly(two_box_heatmap()), symmetric_room(), K, nav_config(CFG, goal_search=True), kf)
    xya, share = search(rgb, depth, TILT)
    ahead = xya[:2] + 1.0 * np.array([math.cos(xya[2]), math.sin(xya[2])])  # the face 1 m ahead
    assert 0.9 < ahead[0] < 2.1 and 1.4 < ahead[1] < 2.6 and share > 0.9  # on the red box (x 1-2, y 1.5-2.5)
    assert len(search.last.candidates) > len(locate.last.candidates)


def test_keyframes_of_mismatched_shapes_are_refused():
    with pytest.raises(ValueError, match="must agree"):
        KeyframeAppearance(np.zeros((2, 4, 4, 3), np.uint8), np.zeros((2, 4, 5), np.float32),
                           np.tile(np.eye(4), (2, 1, 1)), K, CFG)
    with pytest.raises(ValueError, match="no keyframes"):
        KeyframeAppearance(np.zeros((0, 4, 4, 3), np.uint8), np.zeros((0, 4, 4), np.float32), np.zeros((0, 4, 4)),
                           K, CFG)
