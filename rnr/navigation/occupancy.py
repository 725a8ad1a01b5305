"""The occupancy map of RNR-Nav (Section IV-C) and its conservative safe region.

A grid ``state`` [U, V] uint8 of :data:`FREE`, :data:`OCCUPIED` or :data:`UNKNOWN` cells, with the
map convention of ``rnr.geometry.point_to_cell``: cell ``(u, v) = (floor((x - x0)/s), floor((y - y0)/s))``
for the origin corner ``origin_xy = (x0, y0)`` and resolution ``s``.  It is built from RGB-D frames
with known poses (:meth:`OccupancyMap.from_frames`): back-projected points in the robot's height
band (``obstacle_min_height`` .. ``obstacle_max_height`` above the floor at z = 0) are obstacles,
points on the floor (``|z| <= floor_max_height``) free the cell, and obstacles win over free.

Safe region (:meth:`OccupancyMap.inflate`): a cell is safe when it is free and its clearance, the
distance from its centre to the nearest edge of a blocking cell, exceeds the inflation radius
(:func:`safe_radius`: the Jackal's circumscribed radius plus ``safety_margin``, so that it may turn
in place anywhere on a path).  Unknown cells block like obstacles by default (``inflate_unknown``):
a floor the camera never saw may hold a low obstacle, and a conservative planner should not bet
on it; the cells a recording robot drove over are known free, which keeps its own track open.
Small unknown pockets enclosed by free cells (:meth:`OccupancyMap.floor_holes`: depth dropouts and
sparsely seen floor, ``unknown_hole_max_m2``) count as free: an obstacle in the height band would
have left points there, and each such hole would otherwise cut a robot-sized disc out of the safe
region (in the default Corridor they cut off the start landmark).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from rnr.config import NavigationConfig
from rnr.errors import DataError
from rnr.geometry import backproject, is_valid_pose, point_to_cell, transform_points
from rnr.io.atomic import atomic_open

FREE, OCCUPIED, UNKNOWN = 0, 1, 2
_FORMAT_VERSION = 1
_COLOURS = {FREE: (245, 245, 245), OCCUPIED: (30, 30, 30), UNKNOWN: (150, 150, 150)}
_UNSAFE_FREE = (250, 200, 160)  # free but within the inflation radius


def robot_radius(cfg: NavigationConfig) -> float:
    """The circumscribed radius of the robot's rectangular footprint, metres."""
    return 0.5 * math.hypot(cfg.robot.robot_length, cfg.robot.robot_width)


def safe_radius(cfg: NavigationConfig) -> float:
    """How far the safe region keeps from blocking cells: robot radius plus ``safety_margin``, metres."""
    return robot_radius(cfg) + cfg.occupancy.safety_margin


def safe_clearance(occupancy: OccupancyMap, cfg: NavigationConfig) -> np.ndarray:
    """The clearance [U, V] metres the navigator's safe region is cut from (``inflate_unknown`` and the floor
    holes of ``unknown_hole_max_m2`` as configured): safe = ``safe_clearance(...) > safe_radius(cfg)``."""
    return occupancy.clearance(cfg.occupancy.inflate_unknown, hole_cells(cfg, occupancy.resolution))


def hole_cells(cfg: NavigationConfig, resolution: float) -> int:
    """``unknown_hole_max_m2`` in cells of ``resolution`` metres (rounded to the nearest whole cell)."""
    return int(round(cfg.occupancy.unknown_hole_max_m2 / resolution ** 2))


def classify_depth(depth: np.ndarray, K: np.ndarray, T_wc: np.ndarray, cfg: NavigationConfig
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The occupancy height rule on one depth frame: ``depth`` [H, W] metres (0 / non-finite invalid, only
    nearer than ``cfg.occupancy.occupancy_max_depth_m`` used), ``K`` [3, 3], ``T_wc`` [4, 4] into a floor-at-0 frame ->
    (floor points [F, 2], obstacle-band points [P, 2]) as that frame's (x, y)."""
    d = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0) & (d <= cfg.occupancy.occupancy_max_depth_m)
    pts = transform_points(T_wc, backproject(np.where(valid, d, 0.0), K)[valid])
    z = pts[:, 2]
    floor = np.abs(z) <= cfg.occupancy.floor_max_height
    obstacle = (z > cfg.occupancy.obstacle_min_height) & (z <= cfg.occupancy.obstacle_max_height)
    return pts[floor, :2], pts[obstacle, :2]


@dataclass
class OccupancyMap:
    """Occupancy grid ``state`` [U, V] uint8 (FREE / OCCUPIED / UNKNOWN), u along x, v along y."""

    state: np.ndarray
    origin_xy: tuple[float, float]
    resolution: float

    def __post_init__(self) -> None:
        self.state = np.asarray(self.state)
        if self.state.ndim != 2 or self.state.dtype != np.uint8:
            raise ValueError(f"state must be a [U, V] uint8 grid, got {self.state.dtype} {self.state.shape}")
        if self.state.size and int(self.state.max()) > UNKNOWN:
            raise ValueError(f"state holds values other than FREE/OCCUPIED/UNKNOWN: max {int(self.state.max())}")
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(f"resolution must be a positive number of metres, got {self.resolution}")
        self.origin_xy = (float(self.origin_xy[0]), float(self.origin_xy[1]))
        self.resolution = float(self.resolution)

    # ------------------------------------------------------------------ cells

    @property
    def shape(self) -> tuple[int, int]:
        return self.state.shape

    @property
    def free(self) -> np.ndarray:
        return self.state == FREE

    @property
    def occupied(self) -> np.ndarray:
        return self.state == OCCUPIED

    @property
    def unknown(self) -> np.ndarray:
        return self.state == UNKNOWN

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x0, y0, x1, y1)`` of the grid's outer edges, metres."""
        x0, y0 = self.origin_xy
        return x0, y0, x0 + self.shape[0] * self.resolution, y0 + self.shape[1] * self.resolution

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """Floor points ``xy`` [..., 2] -> int64 cells ``(u, v)`` [..., 2] (may lie outside the grid)."""
        return point_to_cell(xy, self.origin_xy, self.resolution)

    def cell_to_world(self, uv: np.ndarray) -> np.ndarray:
        """Cells ``(u, v)`` [..., 2] -> the world (x, y) [..., 2] of their centres."""
        return np.asarray(self.origin_xy) + (np.asarray(uv, dtype=np.float64) + 0.5) * self.resolution

    def contains(self, uv: np.ndarray) -> np.ndarray:
        """[...] whether cells ``uv`` [..., 2] lie inside the grid."""
        uv = np.asarray(uv)
        return (uv[..., 0] >= 0) & (uv[..., 0] < self.shape[0]) & (uv[..., 1] >= 0) & (uv[..., 1] < self.shape[1])

    # ------------------------------------------------------------------ safe region

    def floor_holes(self, max_cells: int) -> np.ndarray:
        """[U, V] bool: the unknown pockets (8-connected) of at most ``max_cells`` cells that touch neither an
        occupied cell nor the grid's edge, i.e. whose every neighbour is free: holes in the seen floor."""
        unknown = self.unknown
        if max_cells <= 0 or not unknown.any():
            return np.zeros(self.shape, bool)
        eight = np.ones((3, 3), bool)
        labels, n = ndimage.label(unknown, structure=eight)
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        ok = sizes <= max_cells
        ok[0] = False
        ok[np.unique(labels[ndimage.binary_dilation(self.occupied, structure=eight)])] = False
        edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
        ok[np.unique(edge)] = False
        return ok[labels]

    def clearance(self, inflate_unknown: bool = True, hole_max_cells: int = 0) -> np.ndarray:
        """Distance [U, V] metres from each free cell's centre to the nearest edge of a blocking cell
        (occupied, and unknown or outside the grid when ``inflate_unknown``); 0 in cells that are not free.
        Unknown pockets of :meth:`floor_holes` (``hole_max_cells``) count as free cells."""
        free = self.free | self.floor_holes(hole_max_cells)
        blocking = ~free if inflate_unknown else self.occupied
        # outside the grid is unknown: it blocks when unknown cells do
        padded = np.pad(~blocking, 1, constant_values=not inflate_unknown)
        if not (~padded).any():  # nothing blocks anywhere
            dist = np.full(padded.shape, np.inf)
        else:
            dist = ndimage.distance_transform_edt(padded)
        clear = np.maximum(dist[1:-1, 1:-1] - 0.5, 0.0) * self.resolution
        clear[~free] = 0.0
        return clear

    def inflate(self, radius: float, inflate_unknown: bool = True, hole_max_cells: int = 0) -> np.ndarray:
        """Safe mask [U, V] bool: free cells whose :meth:`clearance` exceeds ``radius`` metres."""
        if not (math.isfinite(radius) and radius >= 0):
            raise ValueError(f"inflation radius must be a non-negative number of metres, got {radius}")
        return self.clearance(inflate_unknown, hole_max_cells) > radius

    # ------------------------------------------------------------------ building

    @classmethod
    def from_frames(cls, depth: np.ndarray, K: np.ndarray, T_wc: np.ndarray, cfg: NavigationConfig,
                    bounds: tuple[float, float, float, float] | None = None, driven: bool = True) -> OccupancyMap:
        """The occupancy map seen by depth frames ``depth`` [N, H, W] metres (0 / non-finite invalid)
        with intrinsics ``K`` [3, 3] and camera-to-world poses ``T_wc`` [N, 4, 4] (floor at z = 0).

        Points nearer than ``cfg.occupancy.occupancy_max_depth_m`` are classified by height: within
        ``cfg.occupancy.floor_max_height`` of the floor -> free; in (``obstacle_min_height``, ``obstacle_max_height``]
        -> obstacle votes.  A cell is OCCUPIED with at least ``cfg.occupancy.obstacle_min_points`` votes, else
        FREE if floor was seen in it (or, with ``driven``, if it lies under a camera position, within half
        the robot width: the robot drove there), else UNKNOWN.  ``bounds`` (x0, y0, x1, y1) fixes the
        grid; by default it spans the classified points and camera positions plus one cell.
        """
        depth = np.asarray(depth)
        K = np.asarray(K, dtype=np.float64)
        T_wc = np.asarray(T_wc, dtype=np.float64)
        if depth.ndim != 3:
            raise ValueError(f"depth must be [N, H, W] metres, got shape {depth.shape}")
        if K.shape != (3, 3):
            raise ValueError(f"K must be [3, 3], got shape {K.shape}")
        if T_wc.shape != (len(depth), 4, 4):
            raise ValueError(f"T_wc must be [{len(depth)}, 4, 4] to match depth, got shape {T_wc.shape}")
        for i, T in enumerate(T_wc):
            if not is_valid_pose(T):
                raise ValueError(f"T_wc[{i}] is not a finite rigid transform (frame {i})")
        if cfg.occupancy.obstacle_max_height <= cfg.occupancy.obstacle_min_height:
            raise ValueError(f"navigation.occupancy.obstacle_max_height ({cfg.occupancy.obstacle_max_height}) "
                             f"must exceed "
                             f"navigation.occupancy.obstacle_min_height ({cfg.occupancy.obstacle_min_height})")
        res = cfg.occupancy.occupancy_resolution

        def classified(i: int) -> tuple[np.ndarray, np.ndarray]:
            return classify_depth(depth[i], K, T_wc[i], cfg)

        cams = T_wc[:, :2, 3]
        if bounds is None:
            lo, hi = cams.min(axis=0), cams.max(axis=0)
            for i in range(len(depth)):
                for xy in classified(i):
                    if len(xy):
                        lo, hi = np.minimum(lo, xy.min(axis=0)), np.maximum(hi, xy.max(axis=0))
            bounds = (lo[0] - res, lo[1] - res, hi[0] + res, hi[1] + res)
        x0, y0, x1, y1 = (float(b) for b in bounds)
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"bounds must be (x0, y0, x1, y1) with x1 > x0 and y1 > y0, got {bounds}")
        shape = (max(1, math.ceil((x1 - x0) / res - 1e-9)), max(1, math.ceil((y1 - y0) / res - 1e-9)))
        grid = cls(np.full(shape, UNKNOWN, np.uint8), (x0, y0), res)

        n_floor = np.zeros(shape[0] * shape[1], np.int64)
        n_obstacle = np.zeros_like(n_floor)
        for i in range(len(depth)):
            for xy, counts in zip(classified(i), (n_floor, n_obstacle), strict=True):
                uv = grid.world_to_cell(xy)
                uv = uv[grid.contains(uv)]
                counts += np.bincount(uv[:, 0] * shape[1] + uv[:, 1], minlength=counts.size)
        free = (n_floor > 0).reshape(shape)
        if driven:
            free |= grid._discs(cams, 0.5 * cfg.robot.robot_width)
        grid.state[free] = FREE
        grid.state[(n_obstacle >= cfg.occupancy.obstacle_min_points).reshape(shape)] = OCCUPIED
        return grid

    def _discs(self, centres: np.ndarray, radius: float) -> np.ndarray:
        """[U, V] bool: cells whose centre lies within ``radius`` of any of ``centres`` [M, 2]."""
        out = np.zeros(self.shape, bool)
        r = math.ceil(radius / self.resolution) + 1
        for c in np.asarray(centres, dtype=np.float64).reshape(-1, 2):
            u0, v0 = self.world_to_cell(c)
            us = np.arange(max(u0 - r, 0), min(u0 + r + 1, self.shape[0]))
            vs = np.arange(max(v0 - r, 0), min(v0 + r + 1, self.shape[1]))
            if not (len(us) and len(vs)):
                continue
            uu, vv = np.meshgrid(us, vs, indexing="ij")
            centre_xy = self.cell_to_world(np.stack([uu, vv], -1))
            out[uu, vv] |= np.linalg.norm(centre_xy - c, axis=-1) <= radius
        return out

    # ------------------------------------------------------------------ files

    def save(self, path: Path | str) -> None:
        """Write ``.npz`` (state, origin_xy, resolution, version) atomically."""
        with atomic_open(path, "wb") as fh:
            np.savez_compressed(fh, state=self.state, origin_xy=np.asarray(self.origin_xy, np.float64),
                                resolution=np.float64(self.resolution), version=np.int64(_FORMAT_VERSION))

    @classmethod
    def load(cls, path: Path | str) -> OccupancyMap:
        """Read a map written by :meth:`save`; DataError naming the file and key when it is malformed."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                missing = {"state", "origin_xy", "resolution", "version"} - set(data.files)
                if missing:
                    raise DataError(f"{path}: occupancy map lacks key(s) {', '.join(sorted(missing))}")
                if int(data["version"]) != _FORMAT_VERSION:
                    raise DataError(f"{path}: occupancy map version {int(data['version'])}, expected {_FORMAT_VERSION}")
                state, origin, res = data["state"], data["origin_xy"], float(data["resolution"])
        except (OSError, ValueError) as e:
            if isinstance(e, DataError):
                raise
            raise DataError(f"{path}: not a readable occupancy map .npz ({e})") from e
        if origin.shape != (2,) or not np.isfinite(origin).all():
            raise DataError(f"{path}: key origin_xy must be 2 finite numbers, got {origin.tolist()}")
        try:
            return cls(state, (origin[0], origin[1]), res)
        except ValueError as e:
            raise DataError(f"{path}: key state or resolution is invalid ({e})") from e

    # ------------------------------------------------------------------ figures

    def to_rgb(self, safe: np.ndarray | None = None, paths: tuple = (), points: tuple = (),
               scale: int = 1) -> np.ndarray:
        """A report figure: RGB uint8 [V * scale, U * scale, 3] with +x to the right and +y up.

        Free cells light, obstacles dark, unknown grey; free cells outside ``safe`` [U, V] (if given)
        orange.  ``paths``: world polylines [P, 2] drawn blue; ``points``: world (x, y) marked red.
        """
        img = np.zeros((*self.shape, 3), np.uint8)
        for s, colour in _COLOURS.items():
            img[self.state == s] = colour
        if safe is not None:
            safe = np.asarray(safe, bool)
            if safe.shape != self.shape:
                raise ValueError(f"safe mask must be {self.shape}, got {safe.shape}")
            img[self.free & ~safe] = _UNSAFE_FREE
        for line in paths:
            line = np.asarray(line, dtype=np.float64).reshape(-1, 2)
            for a, b in zip(line[:-1], line[1:], strict=True):
                n = max(2, int(np.ceil(np.linalg.norm(b - a) / (0.25 * self.resolution))) + 1)
                self._mark(img, a + np.linspace(0, 1, n)[:, None] * (b - a), (40, 90, 220))
            self._mark(img, line, (40, 90, 220))
        for p in points:
            self._mark(img, np.asarray(p, dtype=np.float64).reshape(-1, 2), (220, 30, 30))
        img = img.transpose(1, 0, 2)[::-1]  # rows along -y, columns along +x
        return np.ascontiguousarray(np.repeat(np.repeat(img, scale, axis=0), scale, axis=1))

    def _mark(self, img: np.ndarray, xy: np.ndarray, colour: tuple[int, int, int]) -> None:
        uv = self.world_to_cell(xy)
        uv = uv[self.contains(uv)]
        img[uv[:, 0], uv[:, 1]] = colour
