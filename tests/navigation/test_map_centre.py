"""Table III's trivial baseline: an agent that ignores the goal image and stops at the landmark nearest the map's
centre succeeds on exactly the episodes whose goal is within the success radius of that landmark."""

import numpy as np
import pytest

from rnr.data.synthetic_geometry import Landmark
from rnr.navigation.episodes import landmark_pairs
from rnr.navigation.map_centre import MAP_CENTRE, map_centre_episodes, nearest_landmark

LAB = [Landmark("door", 0.0, 0.0, 0.0), Landmark("desk", 4.0, 3.0, 0.0), Landmark("shelf", 8.0, 0.0, 0.0),
       Landmark("sofa", 4.3, 3.2, 1.0)]  # sofa is 0.36 m from desk: stopping at desk also reaches sofa


def test_the_agent_stops_at_the_landmark_nearest_the_centre_whatever_the_goal():
    assert nearest_landmark(LAB, np.array([4.1, 2.0])).name == "desk"
    assert nearest_landmark(LAB, np.array([7.0, 0.5])).name == "shelf"
    with pytest.raises(ValueError, match="no landmark"):
        nearest_landmark([], np.zeros(2))
    pairs = landmark_pairs([m.name for m in LAB])
    episodes = map_centre_episodes("laboratory", LAB, pairs, np.array([4.1, 2.0]), 0.5)
    assert len(episodes) == 12 and {e["stop_at"] for e in episodes} == {"desk"}
    won = {(e["start"], e["goal"]) for e in episodes if e["success"]}
    # the goal desk (from 3 starts) and the goal sofa within 0.5 m of it (from 3 starts): 6 of 12
    assert won == {(s, g) for s, g in pairs if g in ("desk", "sofa")}
    sofa = next(e for e in episodes if e["goal"] == "sofa")
    assert sofa["final_error_m"] == pytest.approx(0.3606, abs=1e-4) and sofa["reason"] == "success"
    assert all(e["reason"] == "stopped_far" and e["final_error_m"] >= 0.5 for e in episodes if not e["success"])
    assert all(e["method"] == MAP_CENTRE for e in episodes)
    tighter = map_centre_episodes("laboratory", LAB, pairs, np.array([4.1, 2.0]), 0.3)
    assert sum(e["success"] for e in tighter) == 3
