"""The robot's four discrete actions (paper IV-C): forward 0.25 m, turn left / right 10 degrees, stop."""

from __future__ import annotations

import enum


class Action(enum.IntEnum):
    """A discrete navigation action; amounts come from ``NavigationConfig`` (``forward_m``, ``turn_deg``).

    LEFT turns towards +y of the body frame (the yaw alpha grows); RIGHT turns the other way.
    """

    FORWARD = 0
    LEFT = 1
    RIGHT = 2
    STOP = 3
