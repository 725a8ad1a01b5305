"""The occupancy map: built from rendered RGB-D frames of synthetic scenes against their ground-truth
footprints, the height band, driven cells, inflation into the safe region, files and figures."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import ndimage

from rnr.config import SyntheticConfig
from rnr.data.synthetic import make_scene, poses_from_angles
from rnr.data.synthetic_geometry import Layout, Obstacle, Room
from rnr.errors import DataError
from rnr.navigation.occupancy import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    OccupancyMap,
    hole_cells,
    robot_radius,
    safe_clearance,
    safe_radius,
)
from tests.conftest import nav_config

CFG = nav_config()
K = np.array([[40.0, 0.0, 39.5], [0.0, 40.0, 29.5], [0.0, 0.0, 1.0]])  # 80 x 60, wide field of view


def _look_around(scene, positions: np.ndarray, height: float = 0.45, pitch_deg: float = -20.0) -> np.ndarray:
    """Camera poses [8 P, 4, 4]: eight headings at each floor position [P, 2], pitched down."""
    pos = np.repeat(positions, 8, axis=0)
    n = len(pos)
    yaw = np.tile(np.arange(8) * math.pi / 4, len(positions))
    return poses_from_angles(np.column_stack([pos, np.full(n, height)]), yaw, np.full(n, math.radians(pitch_deg)),
                             np.zeros(n))


def _render_depth(scene, T: np.ndarray) -> np.ndarray:
    return np.stack([scene.render(Ti, K, 80, 60)[1] for Ti in T])


@pytest.fixture(scope="module")
def scene():
    return make_scene(SyntheticConfig(max_rooms=1), seed=0)


def test_from_frames_finds_the_obstacles_and_frees_the_floor_of_a_synthetic_scene(scene):
    x0, y0, x1, y1 = scene.layout.bounds
    rng = np.random.default_rng(0)
    xy = rng.uniform([x0, y0], [x1, y1], size=(400, 2))
    xy = xy[scene.is_free(xy, 0.4)][:12]
    T = _look_around(scene, xy)
    occ = OccupancyMap.from_frames(_render_depth(scene, T), K, T, CFG, bounds=scene.layout.bounds)
    gt, origin = scene.occupancy_grid(CFG.occupancy.occupancy_resolution)
    assert occ.shape == gt.shape and np.allclose(occ.origin_xy, origin)
    # free cells are free in the ground truth (up to the cells on a footprint's edge)
    assert (occ.free & ndimage.binary_erosion(gt)).sum() <= 0.002 * occ.free.sum()
    # obstacle cells lie on a footprint (up to one cell)
    assert (occ.occupied & ~ndimage.binary_dilation(gt)).sum() <= 0.002 * occ.occupied.sum()
    # most of the walkable floor is seen free
    walkable, _ = scene.occupancy_grid(CFG.occupancy.occupancy_resolution, inflate=0.2)
    assert (occ.free & ~walkable).sum() > 0 and occ.free[~walkable].mean() > 0.85
    # every footprint standing in the height band is found
    band = [o for o in scene.layout.obstacles if o.lo[2] < CFG.occupancy.obstacle_min_height < o.hi[2]]
    assert len(band) >= 3
    for o in band:
        lo, hi = occ.world_to_cell(np.array(o.lo[:2])), occ.world_to_cell(np.array(o.hi[:2]))
        assert occ.occupied[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1].any(), f"{o.label} at {o.centre} not found"


def test_the_height_band_passes_under_a_table_top_and_obstacles_win_over_floor(scene):
    m = scene.layout.rooms[0].wall_mat
    low = Obstacle("box", (2.0, 0.6, 0.0), (2.4, 1.0, 0.2), "object", 0, (m,) * 7)
    top = Obstacle("box", (2.0, 2.6, 0.7), (3.0, 3.4, 0.75), "desk", 0, (m,) * 7)  # above the robot, no legs
    r = scene.layout.rooms[0]
    room = dataclasses.replace(scene, layout=Layout([Room(0.0, 0.0, 4.0, 4.0, r.wall_mat, r.floor_mat,
                                                          r.ceiling_mat)], [], [low, top], 2.6))
    T = _look_around(room, np.array([[1.0, 1.0], [1.0, 3.0], [3.2, 1.8]]))
    occ = OccupancyMap.from_frames(_render_depth(room, T), K, T, CFG, bounds=room.layout.bounds)

    def cells(lo, hi):
        a, b = occ.world_to_cell(np.array(lo)), occ.world_to_cell(np.array(hi))
        return occ.state[a[0] + 1:b[0], a[1] + 1:b[1]]

    box = cells((2.0, 0.6), (2.4, 1.0))
    assert not (box == FREE).any() and (box == OCCUPIED).mean() > 0.6
    under = cells((2.0, 2.6), (3.0, 3.4))
    assert not (under == OCCUPIED).any() and (under == FREE).mean() > 0.5


def test_driven_cells_are_free_and_the_rest_unknown():
    T = poses_from_angles(np.array([[1.0, 1.0, 0.45], [1.5, 1.0, 0.45]]), np.zeros(2), np.zeros(2), np.zeros(2))
    depth = np.zeros((2, 6, 8), np.float32)
    occ = OccupancyMap.from_frames(depth, K, T, CFG, bounds=(0.0, 0.0, 3.0, 2.0))
    assert occ.shape == (60, 40)
    under = occ.world_to_cell(np.array([[1.0, 1.0], [1.5, 1.0], [1.2, 1.0], [1.0, 1.2]]))
    assert (occ.state[under[:, 0], under[:, 1]] == FREE).all()
    assert occ.state[occ.world_to_cell(np.array([2.5, 1.0]))[0], 20] == UNKNOWN
    assert occ.free.sum() < 0.1 * occ.state.size
    none = OccupancyMap.from_frames(depth, K, T, CFG, bounds=(0.0, 0.0, 3.0, 2.0), driven=False)
    assert none.unknown.all()


def test_from_frames_names_a_bad_frame():
    T = np.tile(np.eye(4), (2, 1, 1))
    T[1, 0, 3] = -np.inf
    with pytest.raises(ValueError, match=r"T_wc\[1\]"):
        OccupancyMap.from_frames(np.zeros((2, 4, 4)), K, T, CFG)
    with pytest.raises(ValueError, match="match depth"):
        OccupancyMap.from_frames(np.zeros((3, 4, 4)), K, T, CFG)


def test_cells_and_world_points_round_trip():
    occ = OccupancyMap(np.zeros((10, 20), np.uint8), (-1.0, 2.0), 0.1)
    uv = np.array([[0, 0], [9, 19], [3, 7]])
    assert (occ.world_to_cell(occ.cell_to_world(uv)) == uv).all()
    assert (occ.world_to_cell(np.array([-1.0, 2.0])) == [0, 0]).all()
    assert occ.contains(np.array([[9, 19], [10, 0], [-1, 3]])).tolist() == [True, False, False]
    assert occ.bounds == pytest.approx((-1.0, 2.0, 0.0, 4.0))


def test_inflate_keeps_the_radius_from_obstacles_and_unknown_cells():
    state = np.full((41, 41), FREE, np.uint8)
    state[20, 20] = OCCUPIED
    state[0:3, :] = UNKNOWN
    occ = OccupancyMap(state, (0.0, 0.0), 0.05)
    r = 0.3
    safe = occ.inflate(r)
    centres = occ.cell_to_world(np.stack(np.meshgrid(np.arange(41), np.arange(41), indexing="ij"), -1))
    to_obstacle = np.linalg.norm(centres - occ.cell_to_world(np.array([20, 20])), axis=-1) - 0.025
    x, y = centres[..., 0], centres[..., 1]
    to_unknown = np.minimum.reduce([x - 0.15, y, 2.05 - x, 2.05 - y])  # unknown rows and the grid's outside
    assert not safe[(to_obstacle <= r) | (to_unknown <= r)].any()
    assert safe[(to_obstacle > r + 0.05) & (to_unknown > r + 0.05)].all()
    # unknown cells may also block only themselves (the grid's outside then does not block)
    loose = occ.inflate(r, inflate_unknown=False)
    assert not loose[:3].any() and loose[3, 3] and not loose[to_obstacle <= r].any()
    assert loose[(to_obstacle > r + 0.05) & (x > 0.15)].all()
    assert (safe <= loose).all()
    assert (occ.inflate(0.0) == occ.free).all()
    with pytest.raises(ValueError, match="radius"):
        occ.inflate(-1.0)


def floor_holes_reference(occ: OccupancyMap, max_cells: int) -> np.ndarray:
    """Plain flood fill of :meth:`OccupancyMap.floor_holes`: each 8-connected unknown pocket, kept when it is
    small and every cell next to it lies in the grid and is free."""
    state = occ.state
    U, V = state.shape
    out = np.zeros(state.shape, bool)
    seen = np.zeros(state.shape, bool)
    for u0 in range(U):
        for v0 in range(V):
            if state[u0, v0] != UNKNOWN or seen[u0, v0]:
                continue
            pocket, stack, enclosed = [], [(u0, v0)], True
            seen[u0, v0] = True
            while stack:
                u, v = stack.pop()
                pocket.append((u, v))
                for du in (-1, 0, 1):
                    for dv in (-1, 0, 1):
                        a, b = u + du, v + dv
                        if not (0 <= a < U and 0 <= b < V):
                            enclosed = False
                        elif state[a, b] == OCCUPIED:
                            enclosed = False
                        elif state[a, b] == UNKNOWN and not seen[a, b]:
                            seen[a, b] = True
                            stack.append((a, b))
            if enclosed and len(pocket) <= max_cells:
                for u, v in pocket:
                    out[u, v] = True
    return out


def test_floor_holes_are_small_unknown_pockets_enclosed_by_free_cells():
    state = np.full((30, 30), FREE, np.uint8)
    state[5, 5] = UNKNOWN                      # a one-cell depth hole: free
    state[10:12, 10:12] = UNKNOWN              # four cells: free at max 4, not at max 3
    state[20, 20] = OCCUPIED                   # a pillar with an unseen cell beside it: stays unknown
    state[20, 21] = UNKNOWN
    state[0, 15] = UNKNOWN                     # on the grid's edge: stays unknown
    state[24:29, 5:10] = UNKNOWN               # a large unseen patch: stays unknown
    state[15, 25], state[16, 26] = UNKNOWN, UNKNOWN  # diagonal neighbours: one pocket of two
    occ = OccupancyMap(state, (0.0, 0.0), 0.05)
    holes = occ.floor_holes(4)
    expected = np.zeros_like(holes)
    expected[5, 5] = expected[15, 25] = expected[16, 26] = True
    expected[10:12, 10:12] = True
    assert (holes == expected).all()
    assert not occ.floor_holes(3)[10:12, 10:12].any() and occ.floor_holes(3)[5, 5]
    assert not occ.floor_holes(0).any()
    for max_cells in (0, 1, 3, 4, 25):
        assert (occ.floor_holes(max_cells) == floor_holes_reference(occ, max_cells)).all()


def test_floor_holes_equal_the_reference_on_random_grids():
    rng = np.random.default_rng(3)
    for trial in range(20):
        state = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN], np.uint8), size=(25, 31), p=[0.8, 0.05, 0.15])
        occ = OccupancyMap(state, (0.0, 0.0), 0.05)
        for max_cells in (1, 4, 9):
            assert (occ.floor_holes(max_cells) == floor_holes_reference(occ, max_cells)).all(), (trial, max_cells)


def test_floor_holes_no_longer_cut_the_safe_region():
    state = np.full((41, 41), FREE, np.uint8)
    state[20, 20] = UNKNOWN  # a depth hole in the middle of a seen floor
    occ = OccupancyMap(state, (0.0, 0.0), 0.05)
    cfg = nav_config(CFG, unknown_hole_max_m2=0.01)
    assert hole_cells(cfg, 0.05) == 4
    r = safe_radius(cfg)
    assert not occ.inflate(r)[20, 20] and not occ.inflate(r)[20, 25]  # the raw map: the hole blocks a disc
    safe = safe_clearance(occ, cfg) > r
    assert safe[20, 20] and safe[20, 25]
    assert (safe == occ.inflate(r, hole_max_cells=4)).all()
    off = nav_config(CFG, unknown_hole_max_m2=0.0)
    assert (safe_clearance(occ, off) == occ.clearance(True)).all()


def test_safe_radius_is_the_circumscribed_footprint_plus_the_margin():
    assert robot_radius(CFG) == pytest.approx(0.5 * math.hypot(0.51, 0.43))
    assert safe_radius(CFG) == pytest.approx(robot_radius(CFG) + CFG.occupancy.safety_margin)


def test_save_and_load_round_trip_and_name_a_bad_file(tmp_path):
    rng = np.random.default_rng(1)
    occ = OccupancyMap(rng.integers(0, 3, (7, 9)).astype(np.uint8), (0.5, -1.25), 0.05)
    occ.save(tmp_path / "occ.npz")
    back = OccupancyMap.load(tmp_path / "occ.npz")
    assert (back.state == occ.state).all() and back.origin_xy == occ.origin_xy and back.resolution == 0.05
    np.savez(tmp_path / "bad.npz", state=occ.state, origin_xy=np.zeros(2))
    with pytest.raises(DataError, match="bad.npz.*resolution"):
        OccupancyMap.load(tmp_path / "bad.npz")
    np.savez(tmp_path / "obj.npz", state=np.array([object()]), origin_xy=np.zeros(2), resolution=0.05, version=1)
    with pytest.raises(DataError, match="obj.npz"):
        OccupancyMap.load(tmp_path / "obj.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(DataError, match="junk.npz"):
        OccupancyMap.load(tmp_path / "junk.npz")


def test_to_rgb_draws_y_up_with_paths_and_points():
    state = np.full((10, 6), FREE, np.uint8)
    state[0, 5] = OCCUPIED  # x small, y large: top left of the figure
    occ = OccupancyMap(state, (0.0, 0.0), 0.1)
    img = occ.to_rgb(safe=np.ones((10, 6), bool), paths=[np.array([[0.05, 0.05], [0.95, 0.05]])],
                     points=[np.array([0.95, 0.55])], scale=2)
    assert img.shape == (12, 20, 3) and img.dtype == np.uint8
    assert (img[0, 0] == 30).all()
    assert img[-1, 10, 2] > img[-1, 10, 0]  # the path along the bottom row is blue
    assert img[0, -1, 0] > 200 and img[0, -1, 1] < 100  # the point at the top right is red
