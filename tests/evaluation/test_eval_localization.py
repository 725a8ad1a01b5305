"""The Table II harness: odometry from relative ground truth, sequences, and the summary numbers."""

import math

import numpy as np
import pytest

from rnr.data.store import SceneFrames
from rnr.data.synthetic import poses_from_angles
from rnr.evaluation.localization import (
    FrameRecord,
    evaluation_frames,
    failure_headings,
    noisy_odometry,
    paired_comparison,
    run_sequence,
    summarise,
)
from rnr.localization.api import Estimate, check_odometry
from rnr.localization.pose import apply_delta, planar_pose


def _scene(n=30, seed=0):
    rng = np.random.default_rng(seed)
    yaw = np.cumsum(rng.normal(0, 0.1, n))
    pos = np.column_stack([np.cumsum(np.cos(yaw)) * 0.1, np.cumsum(np.sin(yaw)) * 0.1, np.full(n, 1.2)])
    poses = poses_from_angles(pos, yaw, np.full(n, -0.05), np.zeros(n))
    depth = np.full((n, 6, 8), 1500, np.uint16)
    return SceneFrames(name="s", rgb=np.zeros((n, 6, 8, 3), np.uint8), depth=depth, poses=poses,
                       K=np.eye(3), frame_ids=np.arange(n), map_frames=np.arange(0, n, 10), T_align=np.eye(4))


class DeadReckoning:
    """Integrates odometry from the start pose: the simplest localizer, exact when odometry is."""

    def reset(self, initial=None):
        self.pose = None if initial is None else np.asarray(initial, float)

    def step(self, rgb, depth, odometry_delta, tilt=None):
        d = check_odometry(odometry_delta)
        if d is not None:
            self.pose = apply_delta(self.pose, d)
        return Estimate(*self.pose, ms=1.0)


def test_noise_free_odometry_chains_back_to_the_truth():
    truth = planar_pose(_scene().poses)
    odo = noisy_odometry(truth, 0.0, 0.0, np.random.default_rng(0))
    assert np.isnan(odo[0]).all()
    pose = truth[0]
    for k in range(1, len(truth)):
        pose = apply_delta(pose, odo[k])
    np.testing.assert_allclose(pose, truth[-1], atol=1e-9)


def test_dead_reckoning_with_exact_odometry_has_zero_error_and_full_rr():
    scene = _scene()
    frames = evaluation_frames(scene, 3)
    truth = planar_pose(scene.poses[frames])
    records = run_sequence(DeadReckoning(), scene, frames, noisy_odometry(truth, 0, 0, np.random.default_rng(0)),
                           initial=truth[0])
    s = summarise(records, 0.5)
    assert s["frames"] == len(frames) == 10
    assert s["e_dist"] < 1e-9 and s["e_ori"] < 1e-6 and s["rr"] == 1.0 and s["ms"] == 1.0


def test_noisy_odometry_drifts_and_rr_counts_the_threshold():
    scene = _scene(n=200)
    frames = evaluation_frames(scene, 1)
    truth = planar_pose(scene.poses[frames])
    odo = noisy_odometry(truth, 0.05, 3.0, np.random.default_rng(1))
    records = run_sequence(DeadReckoning(), scene, frames, odo, initial=truth[0])
    d = np.array([r.e_dist for r in records])
    s = summarise(records, 0.5)
    assert d[-1] > d[1]  # drift accumulates
    assert s["rr"] == pytest.approx((d < 0.5).mean())
    assert s["e_ori"] == pytest.approx(np.mean([r.e_ori for r in records]))
    assert 0 < s["rr"] < 1


def test_orientation_error_wraps_around_pi():
    scene = _scene(n=2)
    frames = np.array([0])
    truth = planar_pose(scene.poses[frames])
    off = truth[0] + np.array([0.0, 0.0, 2 * math.pi - 0.1])
    s = summarise(run_sequence(DeadReckoning(), scene, frames, np.full((1, 3), np.nan), initial=off), 0.5)
    assert s["e_ori"] == pytest.approx(math.degrees(0.1), abs=1e-6)


def test_summarise_refuses_an_empty_run():
    with pytest.raises(ValueError, match="no frames"):
        summarise([], 0.5)


def test_read_outs_record_the_same_pass_another_way_and_fall_back_to_the_step():
    scene = _scene()
    frames = evaluation_frames(scene, 3)
    truth = planar_pose(scene.poses[frames])
    loc = DeadReckoning()
    shifted = {"calls": 0}

    def one_metre_east():  # another read-out of the localizer's state; none for the first two frames
        shifted["calls"] += 1
        return None if shifted["calls"] <= 2 else Estimate(loc.pose[0] + 1.0, loc.pose[1], loc.pose[2])

    records = run_sequence(loc, scene, frames, noisy_odometry(truth, 0, 0, np.random.default_rng(0)),
                           initial=truth[0], read_outs={"east": one_metre_east})
    assert shifted["calls"] == len(frames)
    other = [r.read_outs["east"] for r in records]
    assert [r.frame for r in other] == [r.frame for r in records]
    assert all(o.e_dist < 1e-9 for o in other[:2]) and all(abs(o.e_dist - 1.0) < 1e-9 for o in other[2:])
    assert all(o.ms >= r.ms == 1.0 for o, r in zip(other, records, strict=True))
    assert summarise(records, 0.5)["rr"] == 1.0 and summarise(other, 0.5)["rr"] == pytest.approx(0.2)


def _frame(e_dist: float, e_ori: float, frame: int = 0) -> FrameRecord:
    return FrameRecord(frame=frame, estimate=np.zeros(3), truth=np.zeros(3), e_dist=e_dist, e_ori=e_ori, ms=1.0,
                       predict_only=False, converged=True)


def test_failure_headings_put_each_failure_at_its_nearest_quarter_turn():
    records = [_frame(0.1, 170.0)]  # a success: not counted whatever its heading
    records += [_frame(2.0, 3.0), _frame(1.0, 88.0), _frame(0.5, 95.0), _frame(3.0, 179.0), _frame(0.7, 140.0)]
    out = failure_headings(records, 0.5)
    assert out["frames"] == 6 and out["failures"] == 5  # e_dist 0.5 fails: RR counts e_dist < 0.5
    assert out["near_0"] == pytest.approx(0.2) and out["near_90"] == pytest.approx(0.4)
    assert out["near_180"] == pytest.approx(0.4)  # 140 is nearer 180 than 90
    assert out["residual_deg"] == pytest.approx(3.0)  # median of 3, 2, 5, 1, 40
    assert out["near_0"] + out["near_90"] + out["near_180"] == pytest.approx(1.0)
    none = failure_headings([_frame(0.1, 90.0)], 0.5)
    assert none["failures"] == 0 and none["near_90"] is None and none["residual_deg"] is None


def test_paired_comparison_counts_discordant_frames_and_tests_them():
    a = [_frame(d, 0.0, i) for i, d in enumerate([0.1, 0.2, 0.9, 0.3, 1.5, 0.4])]
    b = [_frame(d, 0.0, i) for i, d in enumerate([0.2, 0.6, 0.1, 0.8, 0.7, 0.3])]
    out = paired_comparison(a, b, 0.5)
    assert out["frames"] == 6 and out["only_a"] == 2 and out["only_b"] == 1  # frames 1, 3 / frame 2
    assert out["rr_a"] == pytest.approx(4 / 6) and out["rr_b"] == pytest.approx(3 / 6)
    assert out["rr_p"] == pytest.approx(1.0)  # 2 against 1 discordant frames: nothing
    assert out["e_dist_diff"] == pytest.approx(np.mean([0.1, 0.4, -0.8, 0.5, -0.8, -0.1]))
    assert out["b_closer"] == 3 and 0.0 < out["e_dist_p"] <= 1.0
    lopsided = paired_comparison([_frame(0.1, 0.0, i) for i in range(12)], [_frame(2.0, 0.0, i) for i in range(12)],
                                 0.5)
    assert lopsided["only_a"] == 12 and lopsided["rr_p"] == pytest.approx(2 * 0.5 ** 12)
    assert lopsided["e_dist_p"] < 0.01 and lopsided["b_closer"] == 0
    same = paired_comparison(a, a, 0.5)
    assert same["rr_p"] == 1.0 and same["e_dist_p"] == 1.0 and same["e_dist_diff"] == 0.0
    with pytest.raises(ValueError, match="same frames"):
        paired_comparison(a, b[:5], 0.5)
    with pytest.raises(ValueError, match="same frames"):
        paired_comparison(a, [_frame(0.1, 0.0, i + 1) for i in range(6)], 0.5)
