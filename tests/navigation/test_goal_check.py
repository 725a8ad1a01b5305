"""The goal check: the vectorised likelihood field equals its loop reference; the goal depth's points are
classified like the occupancy map's; of two heatmap modes the one the scan fits wins even when the other is
stronger; the exhaustive scan search finds a goal the heatmap misses; a navigator refuses a goal below its
locator's own confidence threshold."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from rnr.geometry import transform_points
from rnr.localization.heatmap import Heatmap
from rnr.localization.pose import CameraTilt, pose_matrix
from rnr.navigation.goal_check import (
    LikelihoodField,
    Scan,
    check_goal,
    heatmap_candidates,
    heatmap_log_prob_at,
    pose_nms,
    refine_poses,
    scan_from_depth,
    scan_log_likelihood_reference,
    scan_search,
    search_grid,
    yaw_sweep,
)
from rnr.navigation.navigator import GoalNotFound, Navigator
from rnr.navigation.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyMap
from tests.conftest import nav_config
from tests.navigation.conftest import HeatmapOnly, K, symmetric_room, walled

CFG = nav_config(look_around_steps=0, goal_search=False)
"""The heatmap's candidates only; the exhaustive scan search (``goal_search``) has its own tests below."""



def l_room() -> OccupancyMap:
    """8 m x 6 m at 0.05 m: walls all round, an unknown strip, and a 1 m x 1 m box at (5.5, 4.5)."""
    s = walled((160, 120))
    s[100:120, 80:100] = OCCUPIED
    s[20:30, 10:110] = UNKNOWN
    return OccupancyMap(s, (0.0, 0.0), 0.05)


def box_corner_scan(pose: np.ndarray) -> Scan:
    """What a robot at ``pose`` (x, y, alpha) sees of the box's two near faces and the floor before them,
    in its body frame."""
    t = np.linspace(0.0, 1.0, 60)
    faces = np.concatenate([np.stack([np.full_like(t, 5.0), 4.0 + t], 1), np.stack([5.0 + t, np.full_like(t, 4.0)], 1)])
    floor = np.stack(np.meshgrid(np.linspace(4.0, 4.8, 8), np.linspace(3.0, 3.8, 8)), -1).reshape(-1, 2)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    to_body = np.array([[c, s], [-s, c]])
    return Scan((faces - pose[:2]) @ to_body.T, (floor - pose[:2]) @ to_body.T)


def test_vectorised_likelihood_equals_the_loop_reference():
    field = LikelihoodField(l_room(), 0.1, 20.0)
    rng = np.random.default_rng(0)
    scan = Scan(rng.uniform(-3, 3, (37, 2)), rng.uniform(-2, 2, (23, 2)))
    poses = np.column_stack([rng.uniform(-1, 9, 30), rng.uniform(-1, 7, 30), rng.uniform(-math.pi, math.pi, 30)])
    fast = field.log_likelihood(poses, scan)
    np.testing.assert_allclose(fast, scan_log_likelihood_reference(field, poses, scan), rtol=1e-10, atol=1e-10)
    assert fast.std() > 0.1  # the poses are told apart


def test_scan_points_of_a_wall_lie_at_its_distance_in_the_obstacle_band():
    tilt = CameraTilt(height=0.45, pitch=0.0, roll=0.0)
    rows = np.arange(113)
    heights = 0.45 - (rows - K[1, 2]) / K[1, 1] * 2.0  # of a fronto-parallel wall 2 m ahead
    depth = np.full((113, 152), 2.0, np.float32)
    depth[heights < 0.04] = 0.0  # the wall stands on the floor
    depth[:, :10] = 0.0  # invalid pixels are dropped
    scan = scan_from_depth(depth, K, tilt, CFG)
    assert len(scan.obstacle) > 0 and len(scan.floor) == 0
    np.testing.assert_allclose(scan.obstacle[:, 0], 2.0, atol=1e-9)
    # as many obstacle points as pixels whose height is in the band (thinned to goal_scan_points)
    band = (heights > CFG.occupancy.obstacle_min_height) & (heights <= CFG.occupancy.obstacle_max_height)
    per_row = 152 - 10
    assert len(scan.obstacle) == min(CFG.goal_check.goal_scan_points, int(band.sum()) * per_row)
    assert scan.obstacle[:, 1].max() <= (151 - K[0, 2]) / K[0, 0] * 2.0 + 1e-9
    # a floor seen at a pitch: floor points, at the right range
    pitched = CameraTilt(height=0.45, pitch=math.radians(-30.0), roll=0.0)
    T = pose_matrix(np.zeros(3), pitched)
    u, v = np.meshgrid(np.arange(152.0), np.arange(113.0))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    world_rays = rays @ T[:3, :3].T
    z_cam = np.where(world_rays[..., 2] < -1e-6, -0.45 / np.minimum(world_rays[..., 2], -1e-6), 0.0)
    z_cam[z_cam > CFG.occupancy.occupancy_max_depth_m] = 0.0
    floor_scan = scan_from_depth(z_cam.astype(np.float64), K, pitched, CFG)
    assert len(floor_scan.floor) > 0 and len(floor_scan.obstacle) == 0
    hit = transform_points(T, rays[z_cam > 0][:5] * z_cam[z_cam > 0][:5, None])
    np.testing.assert_allclose(hit[:, 2], 0.0, atol=1e-9)


def test_heatmap_candidates_are_suppressed_modes_strongest_first():
    lp = torch.full((36, 20, 20), -math.inf)
    lp[3, 5, 5], lp[3, 6, 5], lp[4, 5, 6], lp[20, 15, 15], lp[3, 5, 9] = -1.0, -1.5, -1.2, -2.0, -3.0
    poses, scores = heatmap_candidates(Heatmap(lp, (0.0, 0.0), 0.25), 10)
    np.testing.assert_allclose(scores, [-1.0, -2.0, -3.0])  # the two neighbours of the peak are suppressed
    np.testing.assert_allclose(poses[0], [5.5 * 0.25, 5.5 * 0.25, 3 * 2 * math.pi / 36])
    np.testing.assert_allclose(poses[1], [15.5 * 0.25, 15.5 * 0.25, 20 * 2 * math.pi / 36])


def box_corner_case():
    """The L room's likelihood field, the box-corner scan from ``truth`` = (3.6, 2.9, 40 deg), and a heatmap
    log_prob [36, 32, 24] (0.25 m cells over the room) whose only mode is a wrong one."""
    field = LikelihoodField(l_room(), CFG.goal_check.goal_scan_sigma_m, CFG.goal_check.goal_scan_kappa)
    truth = np.array([3.6, 2.9, math.radians(40.0)])
    lp = torch.full((36, 32, 24), -math.inf)
    lp[30, 8, 18] = -0.5  # at (2.1, 4.6) facing 300 deg: nothing there fits
    return field, box_corner_scan(truth), truth, lp


def test_the_mode_the_scan_fits_beats_a_stronger_wrong_mode():
    field, scan, truth, lp = box_corner_case()
    lp[4, 14, 11] = -3.0  # a weaker mode near the truth: (3.625, 2.875) at 40 deg
    hm = Heatmap(lp, (0.0, 0.0), 0.25)
    check = check_goal(hm, field, scan, CFG)
    assert check.chosen == 1
    assert np.hypot(*(check.xya[:2] - truth[:2])) < 0.15  # the finest refinement step is 0.05 m, 1.6 deg
    assert abs(math.remainder(check.xya[2] - truth[2], 2 * math.pi)) < math.radians(4.0)
    assert check.inliers > 0.9
    assert check.margin > 5.0  # nothing else fits: unambiguous
    # the wrong pose fits few of the points
    assert field.inlier_share(np.array([2.125, 4.625, math.radians(300.0)]), scan) < 0.5
    # refinement never lowers the likelihood
    start = np.array([[3.5, 3.0, math.radians(30.0)], [2.1, 4.6, 5.2]])
    refined, ll = refine_poses(field, scan, start, CFG.goal_check.goal_refine_m, CFG.goal_check.goal_refine_deg)
    assert (ll >= field.log_likelihood(start, scan) - 1e-12).all()
    assert np.hypot(*(refined[0, :2] - truth[:2])) < np.hypot(*(start[0, :2] - truth[:2]))


def _right_cell_wrong_yaw():
    """The L room, the box-corner scan at 40 deg, and a heatmap whose only mode in the truth's cell is 70 deg
    off (the 40 deg bin there is far weaker), beside a stronger wrong mode elsewhere."""
    truth = np.array([3.6, 2.9, math.radians(40.0)])
    lp = torch.full((36, 32, 24), -math.inf)
    lp[30, 8, 18] = -0.5  # (2.1, 4.6) facing 300 deg: nothing there fits
    lp[:, 14, 11] = -12.0  # every yaw of the truth's cell is possible ...
    lp[11, 14, 11] = -3.0  # ... but the heatmap prefers 110 deg there
    gc = CFG.goal_check
    return LikelihoodField(l_room(), gc.goal_scan_sigma_m, gc.goal_scan_kappa), box_corner_scan(truth), \
        Heatmap(lp, (0.0, 0.0), 0.25), truth


def test_yaw_sweep_adds_each_cells_best_fitting_yaw_after_the_candidates():
    field, scan, hm, truth = _right_cell_wrong_yaw()
    poses, lp = heatmap_candidates(hm, 2, radius_bins=3)
    swept, swept_lp = yaw_sweep(hm, field, scan, poses, lp)
    np.testing.assert_array_equal(swept[:2], poses)  # the originals first, unchanged
    np.testing.assert_array_equal(swept_lp[:2], lp)
    assert len(swept) == 3  # the wrong mode's cell has only its own bin; the truth's cell gets its best one
    assert abs(math.remainder(swept[2, 2] - truth[2], 2 * math.pi)) <= math.radians(5.0)  # the 40 deg bin
    np.testing.assert_array_equal(swept[2, :2], poses[1, :2])
    assert swept_lp[2] == -12.0
    # a candidate already at its best yaw adds nothing
    again, _ = yaw_sweep(hm, field, scan, swept[2:], swept_lp[2:])
    assert len(again) == 1


def test_the_yaw_sweep_finds_a_goal_whose_heatmap_yaw_is_70_degrees_off():
    field, scan, hm, truth = _right_cell_wrong_yaw()
    cfg = nav_config(look_around_steps=0, goal_candidates=2, goal_search=False)
    found = check_goal(hm, field, scan, cfg)
    assert abs(math.remainder(found.xya[2] - truth[2], 2 * math.pi)) < math.radians(4.0)
    assert np.hypot(*(found.xya[:2] - truth[:2])) < 0.15 and found.inliers > 0.9
    off = nav_config(look_around_steps=0, goal_candidates=2, goal_yaw_sweep=False, goal_search=False)
    without = check_goal(hm, field, scan, off)
    assert abs(math.remainder(without.xya[2] - truth[2], 2 * math.pi)) > math.radians(40.0)  # refinement: +-10 deg


def test_navigator_refuses_a_goal_below_the_locators_own_threshold():
    class Locator:
        min_confidence, confidence_param = 0.5, "navigation.goal_check.goal_min_inliers"

        def __call__(self, rgb, depth, tilt):
            return np.array([4.0, 2.0, 0.0]), 0.3

    class Still:
        def reset(self, initial=None):
            pass

    nav = Navigator(Still(), l_room(), CFG, Locator())
    with pytest.raises(GoalNotFound, match="goal_min_inliers = 0.5") as err:
        nav.set_goal(np.zeros((4, 4, 3), np.uint8), np.ones((4, 4), np.float32))
    assert err.value.reason == "low_confidence" and err.value.confidence == pytest.approx(0.3)


def test_a_goal_two_places_explain_equally_is_refused_as_ambiguous():
    from rnr.navigation.methods import CheckedGoal

    occ = symmetric_room()
    rows = np.arange(113)
    heights = 0.45 - (rows - K[1, 2]) / K[1, 1] * 1.0
    depth = np.zeros((113, 152), np.float32)
    depth[(heights > 0.04) & (heights < 0.6), 40:112] = 1.0  # a box face 1 m ahead, nothing else in range
    lp = torch.full((36, 24, 16), -math.inf)
    lp[9, 6, 1], lp[9, 18, 1] = -1.0, -1.1  # in front of either box, facing +y
    locate = CheckedGoal(HeatmapOnly(Heatmap(lp, (0.0, 0.0), 0.25)), occ, K, CFG)
    with pytest.raises(GoalNotFound, match="goal_min_margin") as err:
        locate(np.zeros((113, 152, 3), np.uint8), depth, None)
    assert err.value.reason == "ambiguous" and 0.0 <= locate.last.margin < CFG.goal_check.goal_min_margin
    # one box only: the same image is found in front of it
    single = symmetric_room()
    single.state[80:100, 30:50] = FREE
    locate = CheckedGoal(HeatmapOnly(Heatmap(lp, (0.0, 0.0), 0.25)), single, K, CFG)
    xya, inliers = locate(np.zeros((113, 152, 3), np.uint8), depth, None)
    assert abs(xya[0] - 1.5) < 0.3 and xya[1] < 1.1 and inliers > 0.9
    assert locate.last.margin >= CFG.goal_check.goal_min_margin


def test_the_search_grid_is_every_free_block_centre_at_every_yaw():
    occ = l_room()
    field = LikelihoodField(occ, CFG.goal_check.goal_scan_sigma_m, CFG.goal_check.goal_scan_kappa)
    grid = search_grid(field, 0.25, 12)
    cells = occ.world_to_cell(grid[:, :2])
    assert (occ.state[cells[:, 0], cells[:, 1]] == FREE).all()
    assert ((cells - 2) % 5 == 0).all()  # centre cell of each 5 x 5 block of 0.05 m cells
    expected = int((occ.state[2::5, 2::5] == FREE).sum())
    assert len(grid) == 12 * expected
    np.testing.assert_allclose(np.unique(grid[:, 2]), 2 * math.pi * np.arange(12) / 12)


def test_pose_nms_keeps_the_best_first_and_suppresses_its_neighbours():
    rng = np.random.default_rng(0)
    poses = np.concatenate([rng.uniform(0, 3, (400, 2)), rng.uniform(-math.pi, math.pi, (400, 1))], 1)
    scores = rng.normal(size=400)
    scores[7] = np.nan
    keep = pose_nms(poses, scores, 25, 0.5, 20.0)
    assert 7 not in keep and len(keep) == 25
    assert (np.diff(scores[keep]) <= 0).all()
    assert keep[0] == int(np.nanargmax(scores))
    for a in range(len(keep)):  # no kept pose lies within both radii of a better kept one
        for b in range(a):
            i, j = keep[a], keep[b]
            close = np.hypot(*(poses[i, :2] - poses[j, :2])) < 0.5 and \
                abs(math.remainder(poses[i, 2] - poses[j, 2], 2 * math.pi)) < math.radians(20.0)
            assert not close
    # every pose scoring above the last kept one was kept or is near a better kept one
    last = scores[keep[-1]]
    for i in np.nonzero(scores > last)[0]:
        if i in keep:
            continue
        near = [np.hypot(*(poses[i, :2] - poses[j, :2])) < 0.5 and
                abs(math.remainder(poses[i, 2] - poses[j, 2], 2 * math.pi)) < math.radians(20.0)
                for j in keep if scores[j] >= scores[i]]
        assert any(near)


def test_heatmap_log_prob_at_reads_the_nearest_bin_and_floors_unsupported_poses():
    lp = torch.full((36, 8, 8), -math.inf)
    lp[3, 2, 5], lp[4, 2, 5], lp[0, 7, 7] = -1.0, -2.0, -9.0
    hm = Heatmap(lp, (1.0, 2.0), 0.25)
    at = heatmap_log_prob_at(hm, np.array([[1.6, 3.4, math.radians(31.0)],  # cell (2, 5), bin 3 (30 deg)
                                           [1.6, 3.4, math.radians(39.0)],  # ... bin 4 (40 deg)
                                           [1.6, 3.4, math.radians(200.0)],  # an unobserved bin
                                           [-5.0, 3.4, 0.0]]))  # off the map
    np.testing.assert_allclose(at, [-1.0, -2.0, -9.0, -9.0])


def test_the_search_finds_a_goal_whose_place_the_heatmap_misses():
    field, scan, truth, lp = box_corner_case()  # the heatmap's only mode is the wrong one
    hm = Heatmap(lp, (0.0, 0.0), 0.25)
    search = nav_config(look_around_steps=0, goal_search=True, goal_search_modes=16)
    found, ll = scan_search(field, scan, search)
    assert len(found) == 16 and (np.diff(ll) <= 0).all()
    assert np.hypot(*(found[0, :2] - truth[:2])) < 0.3  # the best grid pose lies next to the truth
    checked = check_goal(hm, field, scan, search)
    assert checked.chosen >= 1  # a searched candidate, not the heatmap's mode
    assert np.hypot(*(checked.xya[:2] - truth[:2])) < 0.15
    assert abs(math.remainder(checked.xya[2] - truth[2], 2 * math.pi)) < math.radians(4.0)
    assert checked.inliers > 0.9
    without = check_goal(hm, field, scan, CFG)
    assert np.hypot(*(without.xya[:2] - truth[:2])) > 1.0


def _choice(shares: np.ndarray, base: np.ndarray, poses: np.ndarray, nats: float, margin_m: float):
    """check_goal's chosen index and margin from the candidates' shares (NaN: not scored)."""
    total = np.where(np.isnan(shares), -np.inf, base + nats * np.nan_to_num(shares))
    j = int(np.argmax(total))
    far = np.hypot(*(poses[:, :2] - poses[j, :2]).T) > margin_m
    return j, (float(total[j] - total[far].max()) if far.any() else math.inf)


class _Shares:
    """An appearance callback over fixed candidates: each pose's share from ``truth``, the indices asked recorded."""

    def __init__(self, poses: np.ndarray, truth: np.ndarray):
        self.poses, self.truth, self.asked = poses, truth, []

    def __call__(self, p: np.ndarray) -> np.ndarray:
        idx = [int(np.flatnonzero((self.poses == q).all(1))[0]) for q in p]
        self.asked.extend(idx)
        return self.truth[idx]


def test_scoring_only_the_photometric_shares_that_can_decide_gives_the_choice_and_margin_of_scoring_all():
    """photo_shares_needed against photo_shares_all: random candidates, bases and shares; the same chosen index and
    margin as check_goal computes them, with far fewer shares asked for when the bases spread."""
    from rnr.navigation.goal_check import photo_shares_all, photo_shares_needed

    rng = np.random.default_rng(0)
    asked_total, all_total = 0, 0
    nats, margin_m = 50.0, 1.0
    for trial in range(200):
        k = int(rng.integers(1, 40))
        poses = np.column_stack([rng.uniform(0, 6, k), rng.uniform(0, 6, k), rng.uniform(-3, 3, k)])
        base = -rng.uniform(0, [0.5, 5.0, 50.0, 500.0][trial % 4], k)
        if trial % 7 == 0:
            base[:] = base[0]  # ties everywhere
        truth = rng.uniform(0, 1, k)
        if trial % 5 == 0:
            truth = np.round(truth)  # shares at the bounds 0 and 1
        shares = _Shares(poses, truth)
        needed = photo_shares_needed(poses, base, nats, margin_m, shares)
        full = photo_shares_all(poses, _Shares(poses, truth))
        assert np.array_equal(full, truth)
        scored = ~np.isnan(needed)
        assert np.array_equal(needed[scored], truth[scored]) and len(set(shares.asked)) == len(shares.asked)
        assert _choice(needed, base, poses, nats, margin_m) == _choice(full, base, poses, nats, margin_m)
        asked_total, all_total = asked_total + len(shares.asked), all_total + k
    assert asked_total < 0.7 * all_total


def test_check_goal_with_keyframe_shares_chooses_as_scoring_every_candidate_does():
    """check_goal's pruned photometric term against the same check with every candidate's share scored."""
    field, scan, truth, lp = box_corner_case()
    lp[4, 14, 11] = -3.0
    hm = Heatmap(lp, (0.0, 0.0), 0.25)

    def appearance(p):  # a share that varies over the poses, highest near the truth
        return np.exp(-np.hypot(p[:, 0] - truth[0], p[:, 1] - truth[1]))

    for nats in (50.0, 5.0):  # the default, and a weight below the candidates' spread
        cfg = nav_config(look_around_steps=0, goal_search=True, goal_search_modes=16, goal_photo_nats=nats)
        pruned = check_goal(hm, field, scan, cfg, appearance)
        every = check_goal(hm, field, scan, cfg, appearance, prune_photo=False)
        assert pruned.chosen == every.chosen and pruned.margin == every.margin
        np.testing.assert_array_equal(pruned.xya, every.xya)
        assert pruned.photo[pruned.chosen] == every.photo[every.chosen] and not np.isnan(every.photo).any()
