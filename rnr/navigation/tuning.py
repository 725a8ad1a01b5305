"""Which episodes the goal check's thresholds were chosen on, against those Table III reports.

``navigation.goal_check`` (``rnr_nav_check``, beyond the paper) was built and set on 2026-12-16/17 against the
failures of the ``navigate`` stage's own episodes, every ordered landmark pair of the Laboratory and the Corridor
of ``data_seed`` 0, the only episodes the project has: ``goal_search`` and ``goal_yaw_sweep`` were switched on for
the plant_pillar episodes they fixed (docs/studies/goal-check-search.md: 31/32 against 25/32 on those episodes;
commit eb24faa), and its thresholds (``goal_min_margin``, ``goal_min_photo``, ``goal_min_inliers``, ...) were set
in the same loop.  No held-out episodes were kept.  :data:`GOAL_CHECK_TUNING` records those environments'
landmarks; :func:`tuning_protocol` compares them with the episodes a run reports, for the report to say whether
Table III measures the goal check on the episodes it was tuned on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rnr.data.synthetic_geometry import Landmark
from rnr.navigation.episodes import landmark_pairs


@dataclass(frozen=True)
class TuningEpisodes:
    """The episodes a threshold search ran on: every ordered pair of ``landmarks`` (env -> (name, x, y)) of the
    environments of ``data_seed``; ``record``: where the search is written up."""

    data_seed: int
    landmarks: dict[str, tuple[tuple[str, float, float], ...]]
    record: str


GOAL_CHECK_TUNING = TuningEpisodes(
    data_seed=0,
    landmarks={"laboratory": (("sofa_wall", 3.84, 2.06), ("wardrobe_corner", 6.08, 5.16),
                              ("back_shelves", 3.84, 8.26), ("bench_row", 1.5, 6.71), ("plant_pillar", 2.3, 4.13)),
               "corridor": (("corridor_start", 1.2, 1.17), ("door_view", 8.52, 1.17), ("corridor_back", 11.64, 1.17),
                            ("arm_end", 13.38, 6.83))},
    record="docs/studies/goal-check-search.md")
"""The episodes ``navigation.goal_check`` was tuned on (landmark positions rounded to the centimetre)."""

SAME_M = 0.01
"""Landmarks closer than this count as the same place (the record's rounding)."""


def _same_landmarks(ours: list[Landmark], recorded: tuple[tuple[str, float, float], ...]) -> bool:
    return len(ours) == len(recorded) and all(
        m.name == name and np.hypot(m.x - x, m.y - y) < SAME_M for m, (name, x, y) in zip(ours, recorded, strict=True))


def tuning_protocol(data_seed: int, landmarks: dict[str, list[Landmark]],
                    tuned: TuningEpisodes = GOAL_CHECK_TUNING) -> dict[str, Any]:
    """``reports/navigation.json``'s ``goal_check_tuning``: the episodes per environment that Table III reports
    (``table``: every ordered pair of ``landmarks``, env -> the scene's landmarks) and that ``tuned`` ran on, and
    ``same_episodes``: whether they are the same episodes (same data_seed, environments and landmarks)."""
    table = {env: len(landmark_pairs([m.name for m in ms])) for env, ms in landmarks.items()}
    tuned_on = {env: len(landmark_pairs([name for name, _, _ in ms])) for env, ms in tuned.landmarks.items()}
    same = (data_seed == tuned.data_seed and set(landmarks) == set(tuned.landmarks)
            and all(_same_landmarks(list(landmarks[env]), tuned.landmarks[env]) for env in landmarks))
    return {"table": {"data_seed": data_seed, "episodes": table},
            "tuned_on": {"data_seed": tuned.data_seed, "episodes": tuned_on},
            "same_episodes": same, "record": tuned.record}
