"""Shared by the navigation tests: a camera, occupancy rooms and a fixed-heatmap goal locator."""

from __future__ import annotations

import numpy as np

from rnr.localization.heatmap import Heatmap
from rnr.localization.pose import CameraTilt
from rnr.navigation.occupancy import FREE, OCCUPIED, OccupancyMap

K = np.array([[128.0, 0.0, 75.5], [0.0, 128.0, 56.0], [0.0, 0.0, 1.0]])
"""The goal check tests' camera (f = 128)."""


def walled(cells: tuple[int, int]) -> np.ndarray:
    """A free [U, V] state grid with 2-cell walls all round."""
    s = np.full(cells, FREE, np.uint8)
    s[:2] = s[-2:] = OCCUPIED
    s[:, :2] = s[:, -2:] = OCCUPIED
    return s


def symmetric_room() -> OccupancyMap:
    """6 m x 4 m at 0.05 m with two identical 1 m boxes at (1.5, 2) and (4.5, 2): seen from in front, the same."""
    s = walled((120, 80))
    s[20:40, 30:50] = OCCUPIED
    s[80:100, 30:50] = OCCUPIED
    return OccupancyMap(s, (0.0, 0.0), 0.05)


class HeatmapOnly:
    """The correlation side of a goal locator: a fixed heatmap (the occupancy check is under test)."""

    def __init__(self, hm: Heatmap):
        self.hm, self.tilt = hm, CameraTilt(0.45, 0.0, 0.0)

    def heatmap(self, rgb, depth, tilt=None):
        return self.hm
