"""Table III's trivial baseline: an agent that ignores the goal image and stops at the landmark nearest the
centre of the map.

It needs no image and no drive.  Each episode of Table III (the same start and goal landmarks) is scored as if
the robot drove to that landmark and stopped exactly on it: a success when it lies within
``navigation.sim.success_m`` of the goal landmark, the rule :func:`rnr.navigation.episodes.run_episode` applies
to the true final pose.  With no collision, no step limit and no localization error, this is the most such an
agent gets: the share of the episodes whose goal the map's layout alone gives away.  The map's centre is that of
Table II's ``map_centre`` row: the mean of the proposed map's observed cells
(:func:`rnr.evaluation.localization.observed_centre`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rnr.data.synthetic_geometry import Landmark

MAP_CENTRE = "map_centre"
LABEL = "Map centre's landmark (no image)"


def nearest_landmark(landmarks: tuple[Landmark, ...] | list[Landmark], centre_xy: np.ndarray) -> Landmark:
    """The landmark nearest ``centre_xy`` [2] (the first of equals, in the scene's order)."""
    if not landmarks:
        raise ValueError("nearest_landmark: the environment has no landmark")
    return min(landmarks, key=lambda m: float(np.hypot(m.x - centre_xy[0], m.y - centre_xy[1])))


def map_centre_episodes(env: str, landmarks: tuple[Landmark, ...] | list[Landmark], pairs: list[tuple[str, str]],
                        centre_xy: np.ndarray, success_m: float) -> list[dict[str, Any]]:
    """One record per (start, goal) of ``pairs``: where the agent stops (``stop_at``, the landmark nearest
    ``centre_xy``), its distance to the goal landmark (``final_error_m``) and the verdict."""
    by_name = {m.name: m for m in landmarks}
    stop = nearest_landmark(landmarks, centre_xy)
    out = []
    for start, goal in pairs:
        error = float(np.hypot(stop.x - by_name[goal].x, stop.y - by_name[goal].y))
        out.append({"env": env, "method": MAP_CENTRE, "start": start, "goal": goal, "stop_at": stop.name,
                    "success": error < success_m, "reason": "success" if error < success_m else "stopped_far",
                    "final_error_m": round(error, 4)})
    return out
