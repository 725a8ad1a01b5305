"""From bags to what RNR-Nav navigates on: a second drive in the mapping drive's world, odometry deltas,
the occupancy map against the environment's ground truth."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from rnr.config import Config
from rnr.localization.pose import apply_delta, planar_pose
from rnr.navigation.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyMap
from rnr.navigation.record import record_mapping_run
from rnr.navigation.replay import occupancy_agreement, occupancy_from_scene, odometry_deltas, scene_from_bag


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    cfg = Config()
    cfg.navigation = dataclasses.replace(cfg.navigation, mapping_frames=60, mapping_grid_m=3.0, odometry_drift=0.0,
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
