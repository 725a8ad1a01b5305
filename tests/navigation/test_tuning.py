"""Which episodes the goal check was tuned on: the record matches the default environments' landmarks, and a run
on other environments is told apart."""

import dataclasses

from rnr.config import Config
from rnr.data.synthetic import NAV_KINDS, make_scene
from rnr.data.synthetic_geometry import Landmark
from rnr.navigation.tuning import tuning_protocol


def default_landmarks(data_seed=0):
    cfg = Config()
    return {kind: list(make_scene(cfg.synthetic, data_seed, kind).landmarks) for kind in NAV_KINDS}


def test_the_default_episodes_are_those_the_goal_check_was_tuned_on():
    landmarks = default_landmarks()
    out = tuning_protocol(0, landmarks)
    assert out["same_episodes"] is True and out["record"] == "docs/studies/goal-check-search.md"
    assert out["table"] == out["tuned_on"] == {"data_seed": 0, "episodes": {"laboratory": 20, "corridor": 12}}


def test_another_seed_or_moved_landmarks_are_other_episodes():
    landmarks = default_landmarks()
    assert tuning_protocol(1, landmarks)["same_episodes"] is False  # the same landmarks, another seed's episodes
    start = landmarks["corridor"][0]
    moved = dict(landmarks, corridor=[dataclasses.replace(start, x=start.x + 0.05), *landmarks["corridor"][1:]])
    assert tuning_protocol(0, moved)["same_episodes"] is False
    fewer = dict(landmarks, laboratory=landmarks["laboratory"][:4])
    out = tuning_protocol(0, fewer)
    assert out["same_episodes"] is False and out["table"]["episodes"] == {"laboratory": 12, "corridor": 12}
    other = tuning_protocol(0, {"laboratory": [Landmark("a", 0.0, 0.0, 0.0), Landmark("b", 1.0, 0.0, 0.0)]})
    assert other["same_episodes"] is False and other["tuned_on"] == tuning_protocol(0, landmarks)["tuned_on"]
