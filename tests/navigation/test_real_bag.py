"""The replay of a real robot's log: the HoloLens office's first frames as a bag, mapped from its first part with
gravity estimated from its depth, the rest localized by Table II's four correlation methods with the bag's
odometry (untrained tiny models: the harness, not accuracy)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import torch

from rnr.config import from_dict
from rnr.errors import DataError
from rnr.evaluation.localization import CORRELATION_METHODS
from rnr.localization.net import LocalizationNet
from rnr.localization.pose import apply_delta, body_delta
from rnr.model import RNRMapModel, Variant
from rnr.navigation.real_bag import dead_reckoning, read_log, replay_log, replay_summary, split_log
from rnr.navigation.scene_to_bag import record_scene_bag
from tests.real_bag_config import SCENE, tiny_bag_config

TINY = tiny_bag_config(64, 30, 0.6)


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    cfg = from_dict(TINY)
    out = tmp_path_factory.mktemp("real_bag")
    record_scene_bag(cfg, SCENE, out / "bag")
    torch.manual_seed(0)
    models = {"rnr_map": RNRMapModel(cfg.model, Variant(False, False)).eval(),
              "proposed": RNRMapModel(cfg.model, Variant(True, True)).eval()}
    nets = {"rnr_map": LocalizationNet(cfg.localizer, 4, "plain").eval(),
            "proposed": LocalizationNet(cfg.localizer, 4, "weighted").eval()}
    result = replay_log(cfg, models, nets, read_log(out / "bag", cfg), "hololens_office", out / "tracks.png")
    return cfg, out, result


def test_the_first_part_maps_and_the_rest_is_localized_by_every_method(replayed):
    cfg, out, result = replayed
    log = result["log"]
    assert (log["frames"], log["mapping_frames"], log["localized_frames"]) == (30, 18, 12)
    assert log["map_frames"] == 2  # resize.map_fraction (10 %) of the 18 mapping frames
    assert set(result["real_bag"]) == set(CORRELATION_METHODS)
    for row in result["real_bag"].values():
        assert row["frames"] == 12 and 0.0 <= row["rr"] <= 1.0 and 0.0 <= row["e_ori"] <= 180.0
    assert (out / "tracks.png").stat().st_size > 0
    json.dumps(result)  # what the stage writes
    assert "RNR-Map++ w/ PF e_dist" in replay_summary(result)


def test_the_replay_estimates_gravity_from_the_logs_depth(replayed):
    _, _, result = replayed
    gravity = result["log"]["gravity"]
    assert gravity["mode"] == "auto"  # told nothing: the bag holds the scene's y-up world
    assert gravity["up"][1] > math.cos(math.radians(3))
    assert 1.4 < gravity["camera_height_median"] < 1.9


def test_the_odometry_alone_reads_the_bags_drift(replayed):
    _, _, result = replayed
    alone = result["log"]["odometry_alone"]
    assert 0.0 < alone["e_dist"] < 1.0 and alone["end_error_m"] > 0.0  # drift and noise: not the true track


def test_dead_reckoning_of_exact_odometry_is_the_track():
    rng = np.random.default_rng(0)
    truth = np.cumsum(rng.normal(0, 0.1, (10, 3)), axis=0)
    odometry = [np.zeros(3)]  # the odom frame: the first pose at the origin
    for a, b in zip(truth[:-1], truth[1:], strict=True):
        odometry.append(apply_delta(odometry[-1], body_delta(a, b)))
    out = dead_reckoning(np.stack(odometry), truth, 0.5)
    assert out["e_dist"] < 1e-9 and out["rr"] == 1.0


def test_a_log_too_short_to_split_is_an_error():
    frames = [object()] * 10
    assert split_log(frames, 0.3) == 3 and split_log(frames, 0.01) == 1 and split_log(frames, 0.99) == 9
    with pytest.raises(DataError, match="at least 2"):
        split_log(frames[:1], 0.3)


def test_the_log_is_read_on_the_topics_of_the_params(replayed):
    cfg, out, _ = replayed
    cfg = dataclasses.replace(cfg, real_bag=dataclasses.replace(
        cfg.real_bag, topics=dataclasses.replace(cfg.real_bag.topics, odom_topic="/wheel/odometry")))
    with pytest.raises(DataError, match="topic /wheel/odometry is missing"):
        read_log(out / "bag", cfg)
