"""Shortest paths on the safe region (Section IV-C): A* with a plain Dijkstra reference.

The graph is 8-connected over the cells of a safe mask [U, V] bool; a straight step costs 1 and a
diagonal step sqrt(2) (in cells), times the mean of an optional per-cell ``cost`` [U, V] >= 1 of its two
cells (:func:`clearance_cost` makes cells near the edge of the safe region dearer, so that paths keep
off that edge where there is room).  A diagonal step is allowed only when both cells it cuts past are
safe too, so a path never squeezes between two unsafe cells touching at a corner.  A* uses the
octile distance, which is admissible and consistent for these costs, so it returns a path as short as
Dijkstra's (``tests/navigation/test_planner.py`` holds their costs equal); with ``cost`` >= 1 it
stays admissible.

:func:`plan` snaps the start and goal to the nearest safe cell within ``snap_cells`` (a pose
estimate grazing the inflated margin, or a goal photographed close to a wall, still gets a path;
anything farther is no path) and shortcuts the cell path by line of sight.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

SQRT2 = math.sqrt(2.0)
_STEPS = ((1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
          (1, 1, SQRT2), (1, -1, SQRT2), (-1, 1, SQRT2), (-1, -1, SQRT2))

Cell = tuple[int, int]


def octile(a: Cell, b: Cell) -> float:
    """Octile distance between cells ``a`` and ``b`` (the 8-connected path length without obstacles)."""
    du, dv = abs(a[0] - b[0]), abs(a[1] - b[1])
    return du + dv + (SQRT2 - 2.0) * min(du, dv)


def path_cost(path: list[Cell]) -> float:
    """Length of a cell path in cells (sum of its steps' Euclidean lengths)."""
    return float(sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(path[:-1], path[1:], strict=True)))


def _check(safe: np.ndarray, cell: Cell, name: str) -> Cell:
    u, v = int(cell[0]), int(cell[1])
    if not (0 <= u < safe.shape[0] and 0 <= v < safe.shape[1]):
        raise ValueError(f"{name} cell {(u, v)} lies outside the {safe.shape} grid")
    return u, v


def clearance_cost(clearance: np.ndarray, radius: float, band: float, weight: float = 2.0) -> np.ndarray:
    """Per-cell cost [U, V] >= 1: ``1 + weight`` at the edge of the safe region (``clearance`` [U, V] metres
    equal to ``radius``), falling linearly to 1 at ``radius + band`` and beyond."""
    if band <= 0:
        return np.ones(np.shape(clearance))
    near = np.clip(1.0 - (np.asarray(clearance, np.float64) - radius) / band, 0.0, 1.0)
    return 1.0 + weight * near


def _search(safe: np.ndarray, start: Cell, goal: Cell, heuristic: bool,
            cost: np.ndarray | None = None) -> tuple[list[Cell] | None, float]:
    """Best-first search from ``start`` to ``goal`` on ``safe`` [U, V]; A* with ``heuristic``, else Dijkstra."""
    safe = np.asarray(safe, bool)
    if cost is not None:
        cost = np.asarray(cost, np.float64)
        if cost.shape != safe.shape or not (np.isfinite(cost) & (cost >= 1.0)).all():
            raise ValueError(f"cost must be a finite [U, V] = {safe.shape} grid >= 1, got shape {cost.shape}")
    start, goal = _check(safe, start, "start"), _check(safe, goal, "goal")
    if not (safe[start] and safe[goal]):
        return None, math.inf
    # flat indices into the grid padded by one blocked cell: no bounds checks in the inner loop
    n_u, n_v = safe.shape
    w = n_v + 2
    free = np.pad(safe, 1, constant_values=False).ravel().tolist()
    half = None if cost is None else (0.5 * np.pad(cost, 1, constant_values=1.0)).ravel().tolist()
    if heuristic:
        du = np.abs(np.arange(-1, n_u + 1) - goal[0])[:, None]
        dv = np.abs(np.arange(-1, n_v + 1) - goal[1])[None, :]
        h = (du + dv + (SQRT2 - 2.0) * np.minimum(du, dv)).ravel().tolist()
    else:
        h = None
    steps = [(dv + du * w, dv and du * w, du and dv, length) for du, dv, length in _STEPS]
    n = (n_u + 2) * w
    g = [math.inf] * n
    parent = [-1] * n
    closed = bytearray(n)
    s, t = (start[0] + 1) * w + start[1] + 1, (goal[0] + 1) * w + goal[1] + 1
    g[s] = 0.0
    heap = [(h[s] if heuristic else 0.0, 0, s)]
    tie = 1
    push, pop = heapq.heappush, heapq.heappop
    while heap:
        _, _, i = pop(heap)
        if closed[i]:
            continue
        if i == t:
            break
        closed[i] = 1
        gi = g[i]
        for off, corner_u, corner_v, length in steps:
            j = i + off
            if not free[j] or closed[j]:
                continue
            if corner_u and not (free[i + corner_u] and free[i + corner_v]):
                continue  # a diagonal step may not cut past a blocked cell
            gj = gi + (length if half is None else length * (half[i] + half[j]))
            if gj < g[j]:
                g[j] = gj
                parent[j] = i
                push(heap, (gj + h[j] if heuristic else gj, tie, j))
                tie += 1
    if not math.isfinite(g[t]):
        return None, math.inf
    path, i = [], t
    while i != -1:
        u, v = divmod(i, w)
        path.append((u - 1, v - 1))
        i = parent[i]
    return path[::-1], g[t]


def astar(safe: np.ndarray, start: Cell, goal: Cell, cost: np.ndarray | None = None) -> tuple[list[Cell] | None, float]:
    """Cheapest 8-connected path (cells, start and goal included) on ``safe`` [U, V] and its cost (cells,
    weighted by ``cost`` [U, V] >= 1 if given); (None, inf) if there is none."""
    return _search(safe, start, goal, heuristic=True, cost=cost)


def dijkstra(safe: np.ndarray, start: Cell, goal: Cell,
             cost: np.ndarray | None = None) -> tuple[list[Cell] | None, float]:
    """Reference for :func:`astar`: the same graph searched without a heuristic."""
    return _search(safe, start, goal, heuristic=False, cost=cost)


def snap_to_safe(safe: np.ndarray, cell: Cell, max_cells: float) -> Cell | None:
    """The safe cell nearest to ``cell`` (which may lie outside the grid) within ``max_cells`` (Euclidean,
    in cells), ties broken by the smaller (u, v); None when there is none."""
    safe = np.asarray(safe, bool)
    u, v = int(cell[0]), int(cell[1])
    if 0 <= u < safe.shape[0] and 0 <= v < safe.shape[1] and safe[u, v]:
        return u, v
    r = int(math.floor(max_cells))
    u0, u1 = max(u - r, 0), min(u + r + 1, safe.shape[0])
    v0, v1 = max(v - r, 0), min(v + r + 1, safe.shape[1])
    if u0 >= u1 or v0 >= v1:
        return None
    uu, vv = np.nonzero(safe[u0:u1, v0:v1])
    if not len(uu):
        return None
    uu, vv = uu + u0, vv + v0
    d2 = (uu - u) ** 2 + (vv - v) ** 2
    ok = d2 <= max_cells * max_cells + 1e-9
    if not ok.any():
        return None
    k = np.lexsort((vv[ok], uu[ok], d2[ok]))[0]
    return int(uu[ok][k]), int(vv[ok][k])


def segment_cells(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cells [M, 2] int64 passed by the straight segment between continuous grid points ``a`` and ``b`` [2]
    (cell units: cell (u, v) spans [u, u + 1) x [v, v + 1)), sampled every fifth of a cell."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    n = max(2, int(math.ceil(5.0 * float(np.abs(b - a).max()))) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    return np.floor(pts).astype(np.int64)


def line_of_sight(safe: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the segment between continuous grid points ``a`` and ``b`` stays on safe cells of ``safe`` [U, V]."""
    cells = segment_cells(a, b)
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < safe.shape[0]) & (cells[:, 1] >= 0) & (cells[:, 1] < safe.shape[1])
    return bool(inside.all() and safe[cells[:, 0], cells[:, 1]].all())


def shortcut(safe: np.ndarray, path: list[Cell], cost: np.ndarray | None = None) -> list[Cell]:
    """Greedy line-of-sight shortcutting ("string pulling"): from each kept cell of ``path`` walk on while
    the later cells stay visible (cell centres joined by a segment on safe cells) and keep the last visible
    one.  With ``cost`` [U, V] a shortcut must also cost no more than the stretch of path it replaces (the
    segment's cost-weighted length, sampled every fifth of a cell), so it keeps the path's distance from the
    safe region's edge.  The first and last cells stay; every kept segment is on safe cells."""
    if len(path) <= 2:
        return list(path)
    safe = np.asarray(safe, bool)
    centres = np.asarray(path, np.float64) + 0.5
    if cost is not None:
        cost = np.asarray(cost, np.float64)
        c = cost[tuple(np.asarray(path).T)]
        steps = np.linalg.norm(np.diff(centres, axis=0), axis=1) * 0.5 * (c[:-1] + c[1:])
        along = np.concatenate([[0.0], np.cumsum(steps)])

    def visible(i: int, j: int) -> bool:  # path cells lie in the grid, and so do the segments between them
        cells = segment_cells(centres[i], centres[j])
        if not safe[cells[:, 0], cells[:, 1]].all():
            return False
        if cost is None:
            return True
        straight = float(np.linalg.norm(centres[j] - centres[i]) * cost[cells[:, 0], cells[:, 1]].mean())
        return straight <= along[j] - along[i] + 1e-9

    out, i = [path[0]], 0
    while i < len(path) - 1:
        j = i + 1
        while j + 1 < len(path) and visible(i, j + 1):
            j += 1
        out.append(path[j])
        i = j
    return out


def plan(safe_mask: np.ndarray, start_cell: Cell, goal_cell: Cell, snap_cells: float = 10.0,
         smooth: bool = True, cost: np.ndarray | None = None) -> list[Cell] | None:
    """A safe path [(u, v), ...] from ``start_cell`` to ``goal_cell`` on ``safe_mask`` [U, V] bool, or None.

    Both ends snap to the nearest safe cell within ``snap_cells`` (outside that: None).  ``cost`` [U, V]
    >= 1 weights the cells (:func:`clearance_cost`).  With ``smooth`` the A* cell path is shortcut to its
    line-of-sight waypoints (first and last cells kept).
    """
    safe = np.asarray(safe_mask, bool)
    if safe.ndim != 2:
        raise ValueError(f"safe_mask must be [U, V], got shape {safe.shape}")
    start = snap_to_safe(safe, start_cell, snap_cells)
    goal = snap_to_safe(safe, goal_cell, snap_cells)
    if start is None or goal is None:
        return None
    path, _ = astar(safe, start, goal, cost)
    if path is None:
        return None
    return shortcut(safe, path, cost) if smooth else path
