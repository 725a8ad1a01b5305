"""The safe planner: A* held to the Dijkstra reference, walls, corners, snapping and shortcuts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rnr.navigation.planner import (
    astar,
    clearance_cost,
    dijkstra,
    line_of_sight,
    octile,
    path_cost,
    plan,
    shortcut,
    snap_to_safe,
)


def _random_grid(rng: np.random.Generator, n: int = 30, blocked: float = 0.3) -> np.ndarray:
    return rng.random((n, n)) > blocked


def _check_path(safe: np.ndarray, path: list, start, goal) -> None:
    assert path[0] == tuple(start) and path[-1] == tuple(goal)
    for (u, v), (a, b) in zip(path[:-1], path[1:], strict=True):
        assert max(abs(a - u), abs(b - v)) == 1 and safe[a, b]
        if a != u and b != v:
            assert safe[u, b] and safe[a, v], "a diagonal step cut a corner"


@pytest.mark.parametrize("weighted", [False, True])
def test_astar_costs_equal_dijkstra_on_random_grids(weighted):
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(25):
        safe = _random_grid(rng)
        cost = 1.0 + 3.0 * rng.random(safe.shape) if weighted else None
        free = np.argwhere(safe)
        start, goal = (tuple(int(c) for c in free[k]) for k in rng.choice(len(free), 2, replace=False))
        p_a, c_a = astar(safe, start, goal, cost)
        p_d, c_d = dijkstra(safe, start, goal, cost)
        assert (p_a is None) == (p_d is None)
        if p_a is None:
            assert c_a == c_d == math.inf
            continue
        found += 1
        assert c_a == pytest.approx(c_d, rel=1e-12)
        _check_path(safe, p_a, start, goal)
        _check_path(safe, p_d, start, goal)
        if not weighted:
            assert path_cost(p_a) == pytest.approx(c_a)
    assert found >= 10


def test_astar_on_an_empty_grid_costs_the_octile_distance():
    safe = np.ones((20, 15), bool)
    for start, goal in [((0, 0), (19, 14)), ((3, 7), (3, 12)), ((18, 1), (2, 9))]:
        path, c = astar(safe, start, goal)
        assert c == pytest.approx(octile(start, goal)) and path_cost(path) == pytest.approx(c)


def test_no_path_through_a_wall_and_the_way_round_through_a_gap():
    safe = np.ones((20, 20), bool)
    safe[10, :] = False
    assert astar(safe, (2, 10), (17, 10)) == (None, math.inf)
    assert plan(safe, (2, 10), (17, 10)) is None
    safe[10, 3] = True
    path, c = astar(safe, (2, 10), (17, 10))
    assert (10, 3) in path and c > octile((2, 10), (17, 10))
    assert all(safe[p] for p in path)


def test_diagonal_steps_do_not_squeeze_between_corners():
    safe = np.ones((2, 2), bool)
    safe[0, 1] = safe[1, 0] = False
    assert astar(safe, (0, 0), (1, 1))[0] is None
    assert dijkstra(safe, (0, 0), (1, 1))[0] is None


def test_start_and_goal_snap_to_the_nearest_safe_cell_within_the_limit():
    safe = np.zeros((30, 30), bool)
    safe[10:20, 10:20] = True
    assert snap_to_safe(safe, (15, 15), 0) == (15, 15)
    assert snap_to_safe(safe, (15, 6), 5) == (15, 10)
    assert snap_to_safe(safe, (15, 6), 3.5) is None
    assert snap_to_safe(safe, (6, 6), 6) == (10, 10)  # 4 * sqrt(2) = 5.66 cells
    assert snap_to_safe(safe, (-3, 15), 13.0) == (10, 15)  # from outside the grid
    path = plan(safe, (15, 6), (15, 23), snap_cells=4)
    assert path[0] == (15, 10) and path[-1] == (15, 19)
    assert plan(safe, (15, 6), (15, 23), snap_cells=3.9) is None
    with pytest.raises(ValueError, match="outside"):
        astar(safe, (40, 0), (15, 15))


def test_shortcut_keeps_the_ends_and_line_of_sight_and_never_lengthens():
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(20):
        safe = _random_grid(rng, 40, 0.2)
        free = np.argwhere(safe)
        start, goal = (tuple(int(c) for c in free[k]) for k in rng.choice(len(free), 2, replace=False))
        path, _ = astar(safe, start, goal)
        if path is None:
            continue
        checked += 1
        short = shortcut(safe, path)
        assert short[0] == path[0] and short[-1] == path[-1] and set(short) <= set(path)
        for a, b in zip(short[:-1], short[1:], strict=True):
            assert line_of_sight(safe, np.add(a, 0.5), np.add(b, 0.5))
        assert path_cost(short) <= path_cost(path) + 1e-9
    assert checked >= 10
    open_room = np.ones((30, 30), bool)
    assert plan(open_room, (2, 2), (27, 20)) == [(2, 2), (27, 20)]


def test_clearance_cost_keeps_paths_off_the_edge_where_there_is_room():
    safe = np.ones((40, 21), bool)
    safe[:, 0] = safe[:, -1] = False
    clear = np.minimum(np.arange(21), 20 - np.arange(21))[None].repeat(40, 0) * 1.0  # cells from the side walls
    cost = clearance_cost(clear, 1.0, 8.0)
    assert cost.min() == 1.0 and cost[:, 1].max() == pytest.approx(3.0)
    plain = plan(safe, (0, 1), (39, 1), smooth=False)
    kept = plan(safe, (0, 1), (39, 1), smooth=False, cost=cost)
    assert max(v for _, v in plain) == 1
    assert max(v for _, v in kept) >= 5  # it moves towards the middle of the corridor
    assert astar(safe, (0, 1), (39, 1), cost)[1] == pytest.approx(dijkstra(safe, (0, 1), (39, 1), cost)[1])
    short = plan(safe, (0, 1), (39, 1), cost=cost)
    assert short[0] == (0, 1) and short[-1] == (39, 1) and len(short) >= 3  # shortcuts keep the clearance
    with pytest.raises(ValueError, match="cost"):
        astar(safe, (0, 1), (39, 1), np.zeros((40, 21)))
