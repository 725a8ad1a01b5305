"""From bags to what RNR-Nav navigates on: a second drive in the mapping drive's world, odometry deltas,
the occupancy map against the environment's ground truth, and a drive replayed with RNR-Nav's start check."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.data.synthetic import poses_from_angles
from rnr.evaluation.localization import run_sequence
from rnr.localization.api import Estimate, check_odometry
from rnr.localization.pose import apply_delta, planar_pose
from rnr.navigation.navigator import GoalNotFound
from rnr.navigation.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyMap
from rnr.navigation.record import record_mapping_run
from rnr.navigation.replay import (
    occupancy_agreement,
    occupancy_from_scene,
    odometry_deltas,
    replay_drive,
    scene_from_bag,
)
from tests.conftest import nav_config


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    cfg = Config()
    cfg.navigation = nav_config(cfg.navigation, mapping_frames=60, mapping_grid_m=3.0, odometry_drift=0.0,
                                         actuation_noise_xy=0.0, actuation_noise_yaw_deg=0.0)
    out = tmp_path_factory.mktemp("bags")
    record_mapping_run("laboratory", cfg, 0, out / "mapping")
    record_mapping_run("laboratory", cfg, 0, out / "drive", reverse=True, frames=30, robot_seed=9)
    return cfg, out


def test_a_second_drive_lands_in_the_mapping_world_and_its_odometry_chains(recorded):
    cfg, out = recorded
    mapping, _ = scene_from_bag(out / "mapping" / "bag", cfg, "lab")
    drive, odometry = scene_from_bag(out / "drive" / "bag", cfg, "lab_drive", T_align=mapping.T_align)
    assert np.array_equal(drive.T_align, mapping.T_align)
    assert len(drive) == 30 and drive.K[0, 0] == 128.0 and len(drive.map_frames) == len(drive)
    deltas = odometry_deltas(odometry)
    assert np.isnan(deltas[0]).all()
    truth = planar_pose(drive.poses)
    pose = truth[0]
    for d in deltas[1:]:  # drift-free odometry integrates to the reference track
        pose = apply_delta(pose, d)
    np.testing.assert_allclose(pose[:2], truth[-1, :2], atol=1e-6)


def test_the_occupancy_map_of_the_mapping_drive_agrees_with_the_ground_truth(recorded):
    cfg, out = recorded
    mapping, _ = scene_from_bag(out / "mapping" / "bag", cfg, "lab")
    occ = occupancy_from_scene(mapping, cfg)
    env = json.loads((out / "mapping" / "environment.json").read_text())
    truth = np.array([[c == "1" for c in row] for row in env["occupancy"]["rows"]])
    agreement = occupancy_agreement(occ, truth, tuple(env["occupancy"]["origin"]), env["occupancy"]["resolution"])
    assert agreement["free_precision"] > 0.85     # what the map calls free is free (0.89 measured; edges of 5 cm cells)
    assert agreement["obstacle_recall"] > 0.2     # a low camera sees a fair share of the obstacle cells
    assert agreement["free_coverage"] > 0.3


def test_occupancy_agreement_counts_cells():
    truth = np.zeros((4, 4), bool)
    truth[0] = True
    state = np.full((4, 4), FREE, np.uint8)
    state[0, :2] = OCCUPIED
    state[0, 2] = UNKNOWN
    state[3, 3] = OCCUPIED
    a = occupancy_agreement(OccupancyMap(state, (0.0, 0.0), 1.0), truth, (0.0, 0.0), 1.0)
    assert a["obstacle_recall"] == pytest.approx(2 / 3)  # of the known true obstacles (one is unknown)
    assert a["free_precision"] == pytest.approx(11 / 12)
    assert a["free_coverage"] == pytest.approx(11 / 12)


# ---------------------------------------------------------------- replaying a drive with RNR-Nav's start check

def _drive(n=12):
    yaw = np.linspace(0.0, 1.0, n)
    pos = np.column_stack([2.0 + 0.1 * np.arange(n), 3.0 + 0.05 * np.arange(n), np.full(n, 0.45)])
    poses = poses_from_angles(pos, yaw, np.zeros(n), np.zeros(n))
    return SceneFrames(name="drive", rgb=np.zeros((n, 6, 8, 3), np.uint8), depth=np.full((n, 6, 8), 1500, np.uint16),
                       poses=poses, K=np.eye(3), frame_ids=np.arange(n), map_frames=np.arange(n), T_align=np.eye(4))


class DeadReckoning:
    """Integrates odometry from its start pose, or from the map origin when none is given."""

    def reset(self, initial=None):
        self.pose = np.zeros(3) if initial is None else np.asarray(initial, float)

    def step(self, rgb, depth, odometry_delta, tilt=None):
        d = check_odometry(odometry_delta)
        if d is not None:
            self.pose = apply_delta(self.pose, d)
        return Estimate(*self.pose, ms=1.0)


def _exact_deltas(scene):
    return odometry_deltas(planar_pose(scene.poses))


def test_a_found_start_places_the_localizer_and_odometry_carries_it():
    scene = _drive()
    truth = planar_pose(scene.poses)
    calls = []

    def locate(rgb, depth, tilt):
        calls.append(tilt.height)
        return truth[0], 0.9

    records, events = replay_drive(DeadReckoning(), scene, np.arange(len(scene)), _exact_deltas(scene), locate,
                                   check_every=3, min_confidence=0.5)
    assert len(calls) == 1 and calls[0] == pytest.approx(0.45)  # found at once: no further checks
    assert events[0]["found"] and events[0]["frame"] == 0 and events[0]["x"] == pytest.approx(truth[0, 0])
    assert max(r.e_dist for r in records) < 1e-9
    assert records[0].ms >= 1.0 + events[0]["ms"] - 1e-9  # the check's time is the frame's


def test_an_unfound_start_is_retried_every_few_frames_and_the_localizer_runs_meanwhile():
    scene = _drive()
    truth = planar_pose(scene.poses)
    answers = {0: GoalNotFound("two places fit", "ambiguous"), 3: (truth[3], 0.1), 6: (truth[6], 0.8)}
    tried = []

    def locate(rgb, depth, tilt):
        k = len(tried) * 3
        tried.append(k)
        answer = answers[k]
        if isinstance(answer, Exception):
            raise answer
        return answer

    records, events = replay_drive(DeadReckoning(), scene, np.arange(len(scene)), _exact_deltas(scene), locate,
                                   check_every=3, min_confidence=0.5)
    assert tried == [0, 3, 6]
    assert [e["found"] for e in events] == [False, False, True]
    assert events[0]["reason"] == "ambiguous" and events[1]["reason"] == "low_confidence"
    d = np.array([r.e_dist for r in records])
    assert (d[:6] > 1.0).all()  # from the map origin until the start was found
    assert d[6:].max() < 1e-9


def test_without_a_start_check_the_replay_is_run_sequence():
    scene = _drive()
    frames, deltas = np.arange(len(scene)), _exact_deltas(scene)
    records, events = replay_drive(DeadReckoning(), scene, frames, deltas)
    reference = run_sequence(DeadReckoning(), scene, frames, deltas)
    assert events == []
    np.testing.assert_array_equal([r.estimate for r in records], [r.estimate for r in reference])
    np.testing.assert_array_equal([r.e_dist for r in records], [r.e_dist for r in reference])


def test_a_start_check_that_returns_no_pose_is_an_error():
    scene = _drive(3)
    with pytest.raises(ValueError, match="finite"):
        replay_drive(DeadReckoning(), scene, np.arange(3), _exact_deltas(scene),
                     lambda rgb, depth, tilt: (np.array([np.nan, 0.0, 0.0]), 1.0))
