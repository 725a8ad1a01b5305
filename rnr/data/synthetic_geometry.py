"""Procedural indoor layouts: axis-aligned rooms sharing 0.1 m walls, doors between neighbours,
furniture as axis-aligned boxes and vertical cylinders; free-space queries on the floor plan.

Metres; world z up, floor at z = 0; rooms are given by their wall centre lines.  Surface normal
codes used for materials: 0..5 = +x, -x, +y, -y, +z, -z; 6 = the side of a vertical cylinder.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from rnr.data.textures import PHOTOS, Materials, sample_material

WALL_T = 0.1  # wall thickness
DOOR_W = 0.9  # door opening width
DOOR_H = 2.1  # door opening height (raised above tall cameras, see make_layout)
_DOOR_CORNER = 0.55  # least distance from a door to a room corner
_PLAN_CLEARANCE = 0.4  # free space the furniture planner keeps walkable (m from obstacles)


@dataclass(frozen=True)
class Room:
    """A room between its wall centre lines ``[x0, x1] x [y0, y1]``; materials of walls, floor, ceiling."""

    x0: float
    y0: float
    x1: float
    y1: float
    wall_mat: int
    floor_mat: int
    ceiling_mat: int

    @property
    def interior(self) -> tuple[float, float, float, float]:
        """``(x0, y0, x1, y1)`` of the free inside, half a wall thickness in from the centre lines."""
        h = WALL_T / 2
        return (self.x0 + h, self.y0 + h, self.x1 - h, self.y1 - h)


@dataclass(frozen=True)
class Door:
    """An opening in the wall ``x = coord`` (axis 0) or ``y = coord`` (axis 1) between ``rooms`` =
    (room on the low side, room on the high side), centred at ``centre`` along the wall."""

    rooms: tuple[int, int]
    axis: int
    coord: float
    centre: float
    width: float
    height: float

    def passage(self) -> tuple[np.ndarray, np.ndarray]:
        """``lo, hi`` [3]: the box of the opening through the wall's thickness."""
        h, w = WALL_T / 2, self.width / 2
        if self.axis == 0:
            return np.array([self.coord - h, self.centre - w, 0.0]), np.array([self.coord + h, self.centre + w,
                                                                                 self.height])
        return np.array([self.centre - w, self.coord - h, 0.0]), np.array([self.centre + w, self.coord + h,
                                                                             self.height])


@dataclass(frozen=True)
class Obstacle:
    """A box, or a vertical cylinder inscribed in the box ``lo``..``hi`` [3] (square in x, y).

    ``mats``: material id per surface normal code 0..6; ``room``: the room it stands in.
    """

    kind: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    label: str
    room: int
    mats: tuple[int, ...]

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.lo[0] + self.hi[0]) / 2, (self.lo[1] + self.hi[1]) / 2)

    @property
    def radius(self) -> float:
        return (self.hi[0] - self.lo[0]) / 2

    def metadata(self) -> dict:
        out = {"type": self.kind, "label": self.label, "room": self.room,
               "center": [round(c, 4) for c in self.centre], "z": [round(self.lo[2], 4), round(self.hi[2], 4)]}
        if self.kind == "cylinder":
            out["radius"] = round(self.radius, 4)
        else:
            out["size"] = [round(self.hi[0] - self.lo[0], 4), round(self.hi[1] - self.lo[1], 4)]
        return out


def _rect_distance(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance [P, B] from points ``p`` [P, 2] to rectangles ``lo``, ``hi`` [B, 2] (< 0 inside)."""
    q = np.maximum(lo[None] - p[:, None], p[:, None] - hi[None])  # [P, B, 2]
    outside = np.linalg.norm(np.maximum(q, 0), axis=2)
    return outside + np.minimum(q.max(axis=2), 0)


def _in_rects(p: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """[P] whether points ``p`` [P, 2] lie in any of ``rects`` [R, 4] = (x0, y0, x1, y1)."""
    x, y = p[:, :1], p[:, 1:]
    return ((x >= rects[:, 0]) & (x <= rects[:, 2]) & (y >= rects[:, 1]) & (y <= rects[:, 3])).any(axis=1)


@dataclass
class Layout:
    """Rooms, doors and obstacles of one scene; ``height`` is the ceiling height."""

    rooms: list[Room]
    doors: list[Door]
    obstacles: list[Obstacle]
    height: float

    def below(self, height: float) -> Layout:
        """This layout as a robot ``height`` metres tall meets it: without the obstacles whose underside is at or
        above ``height`` (a table top it drives under).  Walls always stay."""
        return Layout(self.rooms, self.doors, [o for o in self.obstacles if o.lo[2] < height], self.height)

    @functools.cached_property
    def walls(self) -> list[tuple[np.ndarray, np.ndarray, str]]:
        """The walls as boxes ``(lo [3], hi [3], label)``: straight runs cut at the doors, and lintels."""
        h = WALL_T / 2
        lines: dict[tuple[int, float], list[tuple[float, float]]] = {}
        for r in self.rooms:
            for axis, coord, a, b in ((0, r.x0, r.y0, r.y1), (0, r.x1, r.y0, r.y1),
                                      (1, r.y0, r.x0, r.x1), (1, r.y1, r.x0, r.x1)):
                lines.setdefault((axis, round(coord, 6)), []).append((a, b))
        out = []
        for (axis, coord), spans in sorted(lines.items()):
            merged: list[list[float]] = []
            for a, b in sorted(spans):
                if merged and a <= merged[-1][1] + 1e-9:
                    merged[-1][1] = max(merged[-1][1], b)
                else:
                    merged.append([a - h, b + h])
            gaps = sorted((d.centre - d.width / 2, d.centre + d.width / 2) for d in self.doors
                          if d.axis == axis and abs(d.coord - coord) < 1e-6)
            for a, b in merged:
                for g0, g1 in gaps:
                    if a < g0 < b:
                        out.append(self._wall_box(axis, coord, a, g0))
                        a = g1
                out.append(self._wall_box(axis, coord, a, b))
        for d in self.doors:
            lo, hi = d.passage()
            out.append((np.array([lo[0], lo[1], d.height]), np.array([hi[0], hi[1], self.height]), "lintel"))
        return out

    def _wall_box(self, axis: int, coord: float, a: float, b: float) -> tuple[np.ndarray, np.ndarray, str]:
        h = WALL_T / 2
        if axis == 0:
            return np.array([coord - h, a, 0.0]), np.array([coord + h, b, self.height]), "wall"
        return np.array([a, coord - h, 0.0]), np.array([b, coord + h, self.height]), "wall"

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x0, y0, x1, y1)``: the outside of the outer walls."""
        h = WALL_T / 2
        return (min(r.x0 for r in self.rooms) - h, min(r.y0 for r in self.rooms) - h,
                max(r.x1 for r in self.rooms) + h, max(r.y1 for r in self.rooms) + h)

    @functools.cached_property
    def _footprints(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Blocking rectangles ``lo, hi`` [B, 2], cylinders [C, 3] (x, y, r) and free rectangles [F, 4]."""
        boxes = [(lo[:2], hi[:2]) for lo, hi, label in self.walls if label == "wall"]
        boxes += [(np.array(o.lo[:2]), np.array(o.hi[:2])) for o in self.obstacles if o.kind == "box"]
        cyl = [(*o.centre, o.radius) for o in self.obstacles if o.kind == "cylinder"]
        inside = [r.interior for r in self.rooms]
        inside += [(*d.passage()[0][:2], *d.passage()[1][:2]) for d in self.doors]
        return (np.array([b[0] for b in boxes]), np.array([b[1] for b in boxes]),
                np.array(cyl, np.float64).reshape(-1, 3), np.array(inside))

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Distance [...] from floor points ``xy`` [..., 2] to the nearest wall or obstacle footprint
        (obstacles of any height; lintels above doors do not count); -1 inside an obstacle or wall,
        or outside the rooms."""
        lo, hi, cyl, inside = self._footprints
        p = np.asarray(xy, np.float64).reshape(-1, 2)
        out = np.empty(len(p))
        for s in range(0, len(p), 4096):
            q = p[s:s + 4096]
            d = _rect_distance(q, lo, hi).min(axis=1)
            if len(cyl):
                d = np.minimum(d, (np.hypot(q[:, :1] - cyl[:, 0], q[:, 1:] - cyl[:, 1]) - cyl[:, 2]).min(axis=1))
            d[(d < 0) | ~_in_rects(q, inside)] = -1.0
            out[s:s + 4096] = d
        return out.reshape(np.shape(xy)[:-1])

    def is_free(self, xy: np.ndarray, radius: float = 0.0) -> np.ndarray:
        """[...] whether a disc of ``radius`` at floor points ``xy`` [..., 2] touches no wall or obstacle."""
        return self.clearance(xy) > radius

    def clearance_grid(self, resolution: float) -> tuple[np.ndarray, tuple[float, float]]:
        """:meth:`clearance` at the centres of a grid over :attr:`bounds`: ``[U, V]`` (u along x) and
        the grid's origin corner ``(x0, y0)``; cell (u, v) holds ``floor((x - x0) / s), floor((y - y0) / s)``."""
        x0, y0, x1, y1 = self.bounds
        u = x0 + (np.arange(math.ceil((x1 - x0) / resolution)) + 0.5) * resolution
        v = y0 + (np.arange(math.ceil((y1 - y0) / resolution)) + 0.5) * resolution
        xy = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1)
        return self.clearance(xy), (x0, y0)

    def occupancy_grid(self, resolution: float = 0.05, inflate: float = 0.0) -> tuple[np.ndarray, tuple[float, float]]:
        """Occupied cells ``[U, V]`` bool (within ``inflate`` of a wall or obstacle, or outside) and the origin."""
        clear, origin = self.clearance_grid(resolution)
        return ~(clear > inflate), origin

    def metadata(self) -> dict:
        """JSON-serialisable rooms, doors, walls, obstacles, bounds and heights."""
        def r4(v):
            return [round(float(x), 4) for x in v]

        doors = []
        for d in self.doors:
            lo, hi = d.passage()
            doors.append({"rooms": list(d.rooms), "axis": "xy"[d.axis], "wall": round(d.coord, 4),
                          "center": r4((lo[:2] + hi[:2]) / 2), "width": d.width, "height": round(d.height, 4)})
        walls = [{"type": "box", "label": label, "center": r4((lo[:2] + hi[:2]) / 2), "size": r4(hi[:2] - lo[:2]),
                  "z": r4([lo[2], hi[2]])} for lo, hi, label in self.walls]
        return {"rooms": [{"id": i, "rect": r4((r.x0, r.y0, r.x1, r.y1)), "interior": r4(r.interior)}
                          for i, r in enumerate(self.rooms)],
                "doors": doors, "walls": walls, "obstacles": [o.metadata() for o in self.obstacles],
                "bounds": r4(self.bounds), "ceiling_height": round(self.height, 4), "wall_thickness": WALL_T}


# --------------------------------------------------------------------------- rooms and doors


def _split_rooms(n: int, rng: np.random.Generator) -> list[tuple[float, float, float, float]]:
    """``n`` rectangles tiling a random footprint, by splitting the room with the longest side."""
    while True:
        area = n * rng.uniform(12.0, 30.0)
        aspect = rng.uniform(0.75, 1.33)
        w = round(math.sqrt(area * aspect), 2)
        rects = [(0.0, 0.0, w, round(area / w, 2))]
        while len(rects) < n:
            i = max(range(len(rects)), key=lambda k: max(rects[k][2] - rects[k][0], rects[k][3] - rects[k][1]))
            x0, y0, x1, y1 = rects[i]
            axis = 0 if x1 - x0 >= y1 - y0 else 1
            a, b = (x0, x1) if axis == 0 else (y0, y1)
            f0, f1 = max(0.35, 2.6 / (b - a)), min(0.65, 1 - 2.6 / (b - a))
            if f0 > f1:
                break
            s = round(a + (b - a) * rng.uniform(f0, f1), 2)
            rects[i:i + 1] = [(x0, y0, s, y1), (s, y0, x1, y1)] if axis == 0 else [(x0, y0, x1, s), (x0, s, x1, y1)]
        if len(rects) == n and max(max(r[2] - r[0], r[3] - r[1]) for r in rects) <= 8.5:
            return rects


def _shared_walls(rects) -> list[tuple[int, int, int, float, float, float]]:
    """``(low room, high room, axis, coord, a, b)`` for every pair sharing a wall run ``[a, b]`` long
    enough for a door."""
    need = DOOR_W + 2 * _DOOR_CORNER
    out = []
    for i, r in enumerate(rects):
        for j, q in enumerate(rects):
            for axis in (0, 1):
                if abs(r[2 + axis] - q[axis]) < 1e-6:  # r's high side is q's low side
                    a, b = max(r[1 - axis], q[1 - axis]), min(r[3 - axis], q[3 - axis])
                    if b - a >= need:
                        out.append((i, j, axis, r[2 + axis], a, b))
    return out


def _doors(rects, rng: np.random.Generator, height: float) -> list[Door] | None:
    """A random spanning tree of doors (plus a few extra); None when the rooms cannot all be connected."""
    edges = _shared_walls(rects)
    parent = list(range(len(rects)))

    def root(k: int) -> int:
        while parent[k] != k:
            k = parent[k]
        return k

    doors = []
    for e in rng.permutation(len(edges)):
        i, j, axis, coord, a, b = edges[e]
        joins = root(i) != root(j)
        if joins or rng.uniform() < 0.25:
            parent[root(i)] = root(j)
            m = _DOOR_CORNER + DOOR_W / 2
            doors.append(Door((i, j), axis, coord, round(rng.uniform(a + m, b - m), 2), DOOR_W, height))
    return doors if len({root(k) for k in range(len(rects))}) == 1 else None


def make_layout(rng: np.random.Generator, materials: Materials, n_rooms: int, camera_height_max: float) -> Layout:
    """A random furnished layout of ``n_rooms`` connected rooms; doors clear ``camera_height_max``."""
    door_h = max(DOOR_H, camera_height_max + 0.3)
    while True:
        rects = _split_rooms(n_rooms, rng)
        doors = _doors(rects, rng, door_h)
        if doors is not None:
            break
    height = max(rng.uniform(2.5, 3.0), door_h + 0.3)
    ceiling = sample_material(materials, rng, "ceiling")
    rooms = [Room(*r, wall_mat=sample_material(materials, rng, "wall"),
                  floor_mat=sample_material(materials, rng, "floor"),
                  ceiling_mat=ceiling if rng.uniform() < 0.7 else sample_material(materials, rng, "ceiling"))
             for r in rects]
    obstacles = []
    for i, room in enumerate(rooms):
        obstacles += _RoomPlanner(i, room, doors, height, rng, materials).furnish()
    return Layout(rooms, doors, obstacles, height)


# --------------------------------------------------------------------------- furniture


def _mats(side: int, top: int | None = None, front: tuple[int, int] | None = None) -> tuple[int, ...]:
    """Per-normal-code materials: ``side`` everywhere, ``top`` on +z, ``front = (code, mat)`` on one face."""
    m = [side] * 7
    if top is not None:
        m[4] = top
    if front is not None:
        m[front[0]] = front[1]
    return tuple(m)


@dataclass
class _RoomPlanner:
    """Places the furniture of one room, keeping the doors reachable and the floor walkable."""

    index: int
    room: Room
    doors: list[Door]
    height: float
    rng: np.random.Generator
    materials: Materials
    obstacles: list[Obstacle] = field(default_factory=list)
    footprints: list[tuple[float, float, float, float]] = field(default_factory=list)
    wall_spans: list[tuple[int, float, float, float]] = field(default_factory=list)  # side, a0, a1, top z

    def __post_init__(self) -> None:
        x0, y0, x1, y1 = self.room.interior
        self.keepout, self.door_points, self.door_spans = [], [], []
        for d in self.doors:
            if self.index not in d.rooms:
                continue
            low = d.rooms[0] == self.index  # the door is in this room's high wall
            side = 2 * d.axis + (1 if low else 0)
            a0, a1 = d.centre - d.width / 2 - 0.35, d.centre + d.width / 2 + 0.35
            self.keepout.append(self._world(side, a0, a1, 0.0, 1.1))
            self.door_spans.append((side, a0, a1))
            z = self._world(side, d.centre, d.centre, 0.5, 0.5)
            self.door_points.append((z[0], z[1]))
        grid = 0.1
        self.grid_xy = np.stack(np.meshgrid(np.arange(x0 + grid / 2, x1, grid), np.arange(y0 + grid / 2, y1, grid),
                                            indexing="ij"), axis=-1)

    # geometry helpers ------------------------------------------------------------------
    def _world(self, side: int, a0: float, a1: float, n0: float, n1: float) -> tuple[float, float, float, float]:
        """Rectangle ``(x0, y0, x1, y1)`` of ``[a0, a1]`` along wall ``side`` and ``[n0, n1]`` out from it
        (side 0: wall x = x0; 1: x = x1; 2: y = y0; 3: y = y1 of the interior)."""
        x0, y0, x1, y1 = self.room.interior
        if side == 0:
            return (x0 + n0, a0, x0 + n1, a1)
        if side == 1:
            return (x1 - n1, a0, x1 - n0, a1)
        if side == 2:
            return (a0, y0 + n0, a1, y0 + n1)
        return (a0, y1 - n1, a1, y1 - n0)

    def _along(self, side: int) -> tuple[float, float]:
        x0, y0, x1, y1 = self.room.interior
        return (y0, y1) if side < 2 else (x0, x1)

    def box(self, rect, z0: float, z1: float, label: str, mats: tuple[int, ...]) -> None:
        self.obstacles.append(Obstacle("box", (rect[0], rect[1], z0), (rect[2], rect[3], z1), label, self.index, mats))

    def cylinder(self, cx: float, cy: float, r: float, z0: float, z1: float, label: str, mat: int) -> None:
        self.obstacles.append(Obstacle("cylinder", (cx - r, cy - r, z0), (cx + r, cy + r, z1), label, self.index,
                                       _mats(mat)))

    def _fits(self, rect, margin: float) -> bool:
        x0, y0, x1, y1 = self.room.interior
        if rect[0] < x0 or rect[1] < y0 or rect[2] > x1 or rect[3] > y1:
            return False
        for q in self.keepout + [(f[0] - margin, f[1] - margin, f[2] + margin, f[3] + margin)
                                 for f in self.footprints]:
            if rect[0] < q[2] and q[0] < rect[2] and rect[1] < q[3] and q[1] < rect[3]:
                return False
        return True

    def _walkable(self, rect) -> bool:
        """Whether the floor stays one walkable region reaching every door with footprint ``rect`` added."""
        x0, y0, x1, y1 = self.room.interior
        p = self.grid_xy.reshape(-1, 2)
        d = np.minimum.reduce([p[:, 0] - x0, x1 - p[:, 0], p[:, 1] - y0, y1 - p[:, 1]])
        fp = np.array(self.footprints + [rect])
        d = np.minimum(d, _rect_distance(p, fp[:, :2], fp[:, 2:]).min(axis=1))
        free = (d > _PLAN_CLEARANCE).reshape(self.grid_xy.shape[:2])
        labels, n = ndimage.label(free, structure=np.ones((3, 3)))
        if n == 0:
            return False
        sizes = np.bincount(labels.ravel())[1:]
        main = int(np.argmax(sizes)) + 1
        if sizes[main - 1] < 0.8 * free.sum():
            return False
        for px, py in self.door_points:
            u, v = int((px - x0) / 0.1), int((py - y0) / 0.1)
            u, v = min(max(u, 0), free.shape[0] - 1), min(max(v, 0), free.shape[1] - 1)
            if labels[u, v] != main:
                return False
        return True

    def _place(self, rect, margin: float = 0.12) -> bool:
        """Claim floor rectangle ``rect`` if it fits (``margin`` from other furniture) and keeps the room walkable."""
        if self._fits(rect, margin) and self._walkable(rect):
            self.footprints.append(rect)
            return True
        return False

    # furnishing ------------------------------------------------------------------------
    def furnish(self) -> list[Obstacle]:
        rng = self.rng
        x0, y0, x1, y1 = self.room.interior
        area = (x1 - x0) * (y1 - y0)
        for _ in range(rng.integers(1, 3 + int(area / 10))):
            self._wall_item(str(rng.choice(["cabinet", "shelf", "shelf", "sofa", "desk", "wardrobe"])))
        for _ in range(rng.integers(0, 2 + int(area / 15))):
            self._free_item(str(rng.choice(["table", "table", "round_table", "pillar", "bin", "crate", "plant",
                                            "chair"])))
        for _ in range(rng.integers(1, 4)):
            self._free_item("floor_clutter")
        for _ in range(rng.integers(1, 5)):
            self._picture()
        return self.obstacles

    def _wall_item(self, kind: str) -> None:
        rng, u = self.rng, self.rng.uniform
        w, d, h = {"cabinet": (u(0.5, 1.6), u(0.35, 0.6), u(0.7, 1.3)), "wardrobe": (u(0.8, 1.6), u(0.5, 0.65),
                                                                                  u(1.8, 2.2)),
                   "shelf": (u(0.7, 1.6), u(0.28, 0.42), u(1.2, 2.1)), "sofa": (u(1.4, 2.4), u(0.8, 1.0), 0.85),
                   "desk": (u(0.9, 1.6), u(0.55, 0.8), u(0.72, 0.78))}[kind]
        for _ in range(20):
            side = int(rng.integers(4))
            lo, hi = self._along(side)
            if hi - lo < w + 0.1:
                continue
            a0 = u(lo + 0.02, hi - w - 0.02)
            rect = self._world(side, a0, a0 + w, 0.01, 0.01 + d)
            if self._place(rect):
                break
        else:
            return
        self.wall_spans.append((side, a0, a0 + w, h))
        getattr(self, f"_build_{kind if kind != 'wardrobe' else 'cabinet'}")(side, a0, w, d, h, rect)

    def _build_cabinet(self, side, a0, w, d, h, rect) -> None:
        body = sample_material(self.materials, self.rng, str(self.rng.choice(["wood", "painted"])))
        front = sample_material(self.materials, self.rng, str(self.rng.choice(["wood", "painted"])))
        self.box(rect, 0.0, h, "cabinet", _mats(body, front=(side, front)))
        if h < 1.4:
            self._clutter_on(rect, h, int(self.rng.integers(0, 3)), min(0.45, self.height - h - 0.2))

    def _build_desk(self, side, a0, w, d, h, rect) -> None:
        self._table(rect, h, "desk")

    def _build_sofa(self, side, a0, w, d, h, rect) -> None:
        m = _mats(sample_material(self.materials, self.rng, "fabric"))
        seat = self.rng.uniform(0.38, 0.45)
        self.box(self._world(side, a0, a0 + w, 0.01, 0.01 + d), 0.0, seat, "sofa", m)
        self.box(self._world(side, a0, a0 + w, 0.01, 0.23), seat, h, "sofa", m)
        for b0 in (a0, a0 + w - 0.18):
            self.box(self._world(side, b0, b0 + 0.18, 0.23, 0.01 + d), seat, seat + 0.2, "sofa", m)

    def _build_shelf(self, side, a0, w, d, h, rect) -> None:
        rng, m = self.rng, _mats(sample_material(self.materials, self.rng, "wood"))
        a1, n1 = a0 + w, 0.01 + d
        self.box(self._world(side, a0, a1, 0.01, 0.03), 0.0, h, "shelf", m)
        for b0 in (a0, a1 - 0.03):
            self.box(self._world(side, b0, b0 + 0.03, 0.03, n1), 0.0, h, "shelf", m)
        levels = np.linspace(0.06, h - 0.025, int(rng.integers(3, 6)))
        for k, z in enumerate(levels):
            self.box(self._world(side, a0 + 0.03, a1 - 0.03, 0.03, n1), z, z + 0.025, "shelf", m)
            room_above = (levels[k + 1] - z - 0.025 if k + 1 < len(levels) else self.height - z - 0.3) - 0.03
            b = a0 + 0.03 + rng.uniform(0.01, 0.1)
            while room_above > 0.08:
                iw = rng.uniform(0.04, 0.3)
                if b + iw > a1 - 0.04:
                    break
                ih, idp = rng.uniform(0.08, min(room_above, 0.35)), rng.uniform(0.1, d - 0.04)
                top = z + 0.025
                mat = sample_material(self.materials, rng, "clutter")
                if rng.uniform() < 0.75:
                    self.box(self._world(side, b, b + iw, 0.04, 0.04 + idp), top, top + ih, "object", _mats(mat))
                else:
                    r = min(iw, idp) / 2
                    cx, cy, _, _ = self._world(side, b + r, b + r, 0.04 + r, 0.04 + r)
                    self.cylinder(cx, cy, r, top, top + ih, "object", mat)
                b += iw + rng.uniform(0.01, 0.15)

    def _table(self, rect, h: float, label: str) -> None:
        m = sample_material(self.materials, self.rng, "wood")
        self.box(rect, h - 0.04, h, label, _mats(m))
        x0, y0, x1, y1 = rect
        for lx, ly in ((x0 + 0.03, y0 + 0.03), (x1 - 0.08, y0 + 0.03), (x0 + 0.03, y1 - 0.08), (x1 - 0.08, y1 - 0.08)):
            self.box((lx, ly, lx + 0.05, ly + 0.05), 0.0, h - 0.04, label, _mats(m))
        self._clutter_on(rect, h, int(self.rng.integers(0, 5)), 0.45)

    def _clutter_on(self, rect, z: float, count: int, max_h: float) -> None:
        """Up to ``count`` small boxes and cylinders standing on the surface ``rect`` at height ``z``."""
        rng, placed = self.rng, []
        limit = min(0.35, rect[2] - rect[0] - 0.04, rect[3] - rect[1] - 0.04)
        if limit < 0.08 or max_h < 0.06:
            return
        for _ in range(count * 4):
            if len(placed) >= count:
                break
            s = rng.uniform(0.06, limit, 2)
            cx = rng.uniform(rect[0] + 0.02 + s[0] / 2, rect[2] - 0.02 - s[0] / 2)
            cy = rng.uniform(rect[1] + 0.02 + s[1] / 2, rect[3] - 0.02 - s[1] / 2)
            q = (cx - s[0] / 2, cy - s[1] / 2, cx + s[0] / 2, cy + s[1] / 2)
            if any(q[0] < p[2] and p[0] < q[2] and q[1] < p[3] and p[1] < q[3] for p in placed):
                continue
            placed.append(q)
            ih, mat = rng.uniform(0.04, max_h), sample_material(self.materials, rng, "clutter")
            if rng.uniform() < 0.6:
                self.box(q, z, z + ih, "object", _mats(mat))
            else:
                self.cylinder(cx, cy, s.min() / 2, z, z + ih, "object", mat)

    def _free_item(self, kind: str) -> None:
        rng, u = self.rng, self.rng.uniform
        size = {"table": (u(0.8, 1.8), u(0.6, 1.0)), "round_table": (2 * u(0.35, 0.6),) * 2,
                "pillar": (2 * u(0.12, 0.3),) * 2, "bin": (2 * u(0.12, 0.25),) * 2,
                "crate": (u(0.3, 0.7), u(0.3, 0.7)), "plant": (2 * u(0.2, 0.4),) * 2, "chair": (0.44, 0.44),
                "floor_clutter": (u(0.12, 0.4), u(0.12, 0.4))}[kind]
        x0, y0, x1, y1 = self.room.interior
        for _ in range(20):
            if x1 - x0 < size[0] + 0.1 or y1 - y0 < size[1] + 0.1:
                return
            cx = u(x0 + size[0] / 2 + 0.05, x1 - size[0] / 2 - 0.05)
            cy = u(y0 + size[1] / 2 + 0.05, y1 - size[1] / 2 - 0.05)
            rect = (cx - size[0] / 2, cy - size[1] / 2, cx + size[0] / 2, cy + size[1] / 2)
            if self._place(rect, margin=0.05 if kind == "floor_clutter" else 0.3):
                break
        else:
            return
        r = size[0] / 2
        if kind == "table":
            self._table(rect, u(0.7, 0.78), "table")
        elif kind == "round_table":
            h, m = u(0.7, 0.78), sample_material(self.materials, rng, "wood")
            self.cylinder(cx, cy, r, h - 0.04, h, "table", m)
            self.cylinder(cx, cy, 0.05, 0.03, h - 0.04, "table", m)
            self.cylinder(cx, cy, 0.25, 0.0, 0.03, "table", m)
            s = r / math.sqrt(2)
            self._clutter_on((cx - s, cy - s, cx + s, cy + s), h, int(rng.integers(0, 3)), 0.4)
        elif kind == "pillar":
            m = sample_material(self.materials, rng, str(rng.choice(["painted", "metal"])))
            if rng.uniform() < 0.6:
                self.cylinder(cx, cy, r, 0.0, self.height, "pillar", m)
            else:
                self.box(rect, 0.0, self.height, "pillar", _mats(m))
        elif kind == "bin":
            self.cylinder(cx, cy, r, 0.0, u(0.3, 0.7), "bin", sample_material(self.materials, rng, "metal"))
        elif kind == "plant":
            pot_h = u(0.25, 0.45)
            self.cylinder(cx, cy, r * u(0.4, 0.6), 0.0, pot_h, "plant", sample_material(self.materials, rng, "painted"))
            self.cylinder(cx, cy, r, pot_h, pot_h + u(0.4, 1.0), "plant", sample_material(self.materials, rng, "plant"))
        elif kind == "chair":
            m = sample_material(self.materials, rng, str(rng.choice(["wood", "metal"])))
            self.box(rect, 0.42, 0.46, "chair", _mats(m))
            for lx, ly in ((rect[0], rect[1]), (rect[2] - 0.04, rect[1]), (rect[0], rect[3] - 0.04),
                           (rect[2] - 0.04, rect[3] - 0.04)):
                self.box((lx, ly, lx + 0.04, ly + 0.04), 0.0, 0.42, "chair", _mats(m))
            back = [(rect[0], rect[1], rect[2], rect[1] + 0.04), (rect[0], rect[3] - 0.04, rect[2], rect[3]),
                    (rect[0], rect[1], rect[0] + 0.04, rect[3]), (rect[2] - 0.04, rect[1], rect[2], rect[3])]
            self.box(back[int(rng.integers(4))], 0.46, 0.9, "chair", _mats(m))
        else:  # crate or floor clutter: a box or cylinder, sometimes with another on top
            mat = sample_material(self.materials, rng, "wood" if kind == "crate" else "clutter")
            h = u(0.25, 0.7) if kind == "crate" else u(0.1, 0.45)
            if kind == "floor_clutter" and rng.uniform() < 0.4:
                self.cylinder(cx, cy, min(size) / 2, 0.0, h, "object", mat)
            else:
                self.box(rect, 0.0, h, kind.replace("floor_clutter", "object"), _mats(mat))
                if rng.uniform() < 0.4:
                    self._clutter_on(rect, h, 1, 0.4)

    def _picture(self) -> None:
        rng, u, bank = self.rng, self.rng.uniform, self.materials.bank
        tex = bank.index(str(rng.choice(PHOTOS)))
        w = u(0.3, 1.0)
        h = w / float(bank.aspect[tex])
        if h > 0.7:
            w, h = 0.7 * w / h, 0.7
        z0 = u(1.2, 1.9 - h)
        for _ in range(10):
            side = int(rng.integers(4))
            lo, hi = self._along(side)
            if hi - lo < w + 0.3:
                continue
            a0 = u(lo + 0.15, hi - w - 0.15)
            blocked = [(s, b0, b1) for s, b0, b1 in self.door_spans]
            blocked += [(s, b0, b1) for s, b0, b1, top in self.wall_spans if top > z0 - 0.05]
            if any(s == side and a0 < b1 + 0.1 and b0 - 0.1 < a0 + w for s, b0, b1 in blocked):
                continue
            break
        else:
            return
        self.wall_spans.append((side, a0, a0 + w, 3.0))
        photo = self.materials.picture(rng, tex, a0, a0 + w, z0, z0 + h, flip=side in (1, 2))
        frame = sample_material(self.materials, rng, str(rng.choice(["wood", "metal", "painted"])))
        self.box(self._world(side, a0, a0 + w, 0.0, u(0.015, 0.03)), z0, z0 + h, "picture",
                 _mats(frame, front=(side, photo)))


# --------------------------------------------------------------------------- the RNR-Nav environments


@dataclass(frozen=True)
class Landmark:
    """A named free floor pose at which a goal image is taken: ``(x, y)`` metres, ``yaw`` radians
    (heading of the optical axis, from +x towards +y)."""

    name: str
    x: float
    y: float
    yaw: float

    @property
    def pose(self) -> np.ndarray:
        """``(x, y, yaw)`` [3] float64."""
        return np.array([self.x, self.y, self.yaw])

    def metadata(self) -> dict:
        return {"name": self.name, "pose": [round(self.x, 4), round(self.y, 4), round(self.yaw, 6)]}


LANDMARK_CLEARANCE = 0.6  # least distance from a landmark to any wall or obstacle (the robot turns there)


def _facing(x: float, y: float, tx: float, ty: float) -> float:
    return math.atan2(ty - y, tx - x)


def _settle(layout: Layout, xy: tuple[float, float], need: float) -> tuple[float, float]:
    """``xy`` itself when it is ``need`` clear of everything, else the nearest such point within 1 m."""
    if layout.clearance(np.array(xy)) >= need:
        return xy
    g = np.arange(-1.0, 1.0001, 0.05)
    cand = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2) + np.array(xy)
    ok = layout.clearance(cand) >= need
    if not ok.any():
        raise ValueError(f"no free landmark pose near {xy}")
    cand = cand[ok]
    best = cand[np.argmin(np.linalg.norm(cand - np.array(xy), axis=1))]
    return (round(float(best[0]), 3), round(float(best[1]), 3))


def _landmarks(layout: Layout, specs) -> list[Landmark]:
    """Landmarks from ``(name, x, y, target x, target y)``: settled on free floor, facing the target."""
    out = []
    for name, x, y, tx, ty in specs:
        sx, sy = _settle(layout, (x, y), LANDMARK_CLEARANCE)
        out.append(Landmark(name, float(sx), float(sy), _facing(sx, sy, tx, ty)))
    return out


def _wall_piece(planner: _RoomPlanner, kind: str, side: int, a0: float, w: float, d: float, h: float) -> None:
    """Furniture ``kind`` (cabinet, wardrobe, shelf, sofa, desk) against wall ``side`` over ``[a0, a0 + w]``."""
    rect = planner._world(side, a0, a0 + w, 0.01, 0.01 + d)
    planner.footprints.append(rect)
    planner.wall_spans.append((side, a0, a0 + w, h))
    getattr(planner, f"_build_{kind if kind != 'wardrobe' else 'cabinet'}")(side, a0, w, d, h, rect)


def make_laboratory(rng: np.random.Generator, materials: Materials) -> tuple[Layout, list[Landmark]]:
    """One large furnished room (about 8 x 10 m) rich in distinct objects and textures: benches,
    shelves, cabinets and a sofa along the walls, a central bench, a round table, a pillar, a plant,
    crates and pictures, with aisles of at least ~1 m; and its 5 landmarks (each facing a different
    part of the room, 2.3 m or more apart)."""
    u = rng.uniform
    W, L = round(u(7.6, 8.4), 2), round(u(9.6, 10.4), 2)
    height = round(u(2.7, 3.0), 3)
    room = Room(0.0, 0.0, W, L, sample_material(materials, rng, "wall"), sample_material(materials, rng, "floor"),
                sample_material(materials, rng, "ceiling"))
    p = _RoomPlanner(0, room, [], height, rng, materials)
    wall_items = [  # (kind, side, a0, width, depth, height); sides 0: x = 0, 1: x = W, 2: y = 0, 3: y = L
        ("desk", 0, 0.6, 1.8, 0.75, 0.76), ("desk", 0, 2.8, 1.6, 0.75, 0.76), ("shelf", 0, 5.2, 1.4, 0.4, 1.9),
        ("cabinet", 0, 7.2, 1.0, 0.5, 0.9),
        ("shelf", 1, 0.8, 1.4, 0.35, 1.8), ("wardrobe", 1, 2.6, 1.0, 0.6, 2.0), ("desk", 1, 5.0, 1.8, 0.75, 0.76),
        ("shelf", 1, 7.4, 1.4, 0.4, 1.2),
        ("sofa", 2, 1.2, 2.0, 0.9, 0.85), ("cabinet", 2, 4.8, 1.0, 0.5, 1.0),
        ("shelf", 3, 1.0, 1.4, 0.4, 2.0), ("desk", 3, 3.2, 1.6, 0.7, 0.76), ("cabinet", 3, 5.6, 1.0, 0.5, 1.1),
    ]
    for kind, side, a0, w, d, h in wall_items:
        _wall_piece(p, kind, side, a0 + u(-0.1, 0.1), w * u(0.9, 1.05), d, h * u(0.95, 1.05))
    cx, cy = W / 2, L / 2
    bench = (cx - 1.0, cy - 0.45, cx + 1.0, cy + 0.45)  # the central lab bench
    p.footprints.append(bench)
    p._table(bench, u(0.74, 0.8), "table")
    rx, ry, r = 2.6, 0.78 * L, u(0.45, 0.55)  # round table
    wood = sample_material(materials, rng, "wood")
    p.cylinder(rx, ry, r, 0.7, 0.74, "table", wood)
    p.cylinder(rx, ry, 0.05, 0.03, 0.7, "table", wood)
    p.cylinder(rx, ry, 0.25, 0.0, 0.03, "table", wood)
    p._clutter_on((rx - r / 1.5, ry - r / 1.5, rx + r / 1.5, ry + r / 1.5), 0.74, 3, 0.4)
    p.cylinder(0.7 * W, 0.3 * L, u(0.18, 0.24), 0.0, height, "pillar", sample_material(materials, rng, "painted"))
    px, py, pr, pot = 0.3 * W, 0.25 * L, u(0.25, 0.32), u(0.3, 0.45)  # a potted plant
    p.cylinder(px, py, 0.55 * pr, 0.0, pot, "plant", sample_material(materials, rng, "painted"))
    p.cylinder(px, py, pr, pot, pot + u(0.6, 1.0), "plant", sample_material(materials, rng, "plant"))
    kx, ky = 0.72 * W, 0.75 * L  # two stacked crates
    crate = (kx - 0.3, ky - 0.3, kx + 0.3, ky + 0.3)
    p.box(crate, 0.0, 0.5, "crate", _mats(sample_material(materials, rng, "wood")))
    top = _mats(sample_material(materials, rng, "wood"))
    p.box((kx - 0.2, ky - 0.22, kx + 0.22, ky + 0.2), 0.5, 0.85, "crate", top)
    p.cylinder(W - 1.3, 0.6, 0.18, 0.0, 0.55, "bin", sample_material(materials, rng, "metal"))
    for _ in range(7):
        p._picture()
    layout = Layout([room], [], p.obstacles, height)
    landmarks = _landmarks(layout, [
        ("sofa_wall", 0.5 * W, 0.2 * L, 0.5 * W, 0.0), ("wardrobe_corner", W - 1.6, 0.5 * L, W, 0.35 * L),
        ("back_shelves", 0.5 * W, 0.8 * L, 0.35 * W, L), ("bench_row", 1.5, 0.65 * L, 0.0, 0.5 * L),
        ("plant_pillar", 0.3 * W, 0.4 * L, 0.7 * W, 0.3 * L)])
    return layout, landmarks


def make_corridor(rng: np.random.Generator, materials: Materials) -> tuple[Layout, list[Landmark]]:
    """An L-shaped corridor (2.2-2.4 m wide, a 14-16 m long arm and a 5-6 m short one, joined by a
    wide opening) with monotonous walls, floor and ceiling, a few closed doors, a fire extinguisher,
    a bin and a notice board; and its 4 landmarks (3 m or more apart)."""
    u = rng.uniform
    w, la, lb = round(u(2.2, 2.4), 2), round(u(14.0, 16.0), 2), round(u(5.0, 6.0), 2)
    height = round(u(2.5, 2.7), 3)
    wall = materials.textured(rng, ("moon", "cell"), (2.0, 3.0), np.full(3, u(0.8, 0.92)), (0.04, 0.1), banded=True)
    floor = materials.textured(rng, ("gravel", "cell"), (1.0, 2.0), np.full(3, u(0.45, 0.6)), (0.1, 0.2))
    ceiling = sample_material(materials, rng, "ceiling")
    rooms = [Room(0.0, 0.0, la, w, wall, floor, ceiling), Room(la - w, w, la, w + lb, wall, floor, ceiling)]
    doors = [Door((0, 1), 1, w, round(la - w / 2, 3), round(w - 0.3, 3), round(height - 0.3, 3))]
    a = _RoomPlanner(0, rooms[0], doors, height, rng, materials)
    door_mat = sample_material(materials, rng, "painted")
    door_x = []
    for k, x in enumerate(np.linspace(2.5, la - w - 1.5, 4)):  # closed doors, alternating sides
        x = float(x + u(-0.4, 0.4))
        side = 2 if k % 2 == 0 else 3
        a.box(a._world(side, x, x + 0.9, 0.0, 0.04), 0.0, 2.05, "door", _mats(door_mat))
        door_x.append(x + 0.45)
    y_far = w - 0.05 - 0.1
    a.cylinder(0.45 * la, y_far, 0.08, 0.0, 0.6, "extinguisher", sample_material(materials, rng, "painted"))
    a.cylinder(0.2 * la, 0.24, 0.17, 0.0, 0.6, "bin", sample_material(materials, rng, "metal"))
    b = _RoomPlanner(1, rooms[1], doors, height, rng, materials)
    b._picture()  # a notice board in the short arm
    layout = Layout(rooms, doors, a.obstacles + b.obstacles, height)
    half = w / 2
    landmarks = _landmarks(layout, [
        ("corridor_start", 1.2, half, la, half), ("door_view", door_x[2], half, door_x[2], 0.0),
        ("corridor_back", 0.8 * la, half, 0.0, half), ("arm_end", la - half, w + lb - 1.2, la - half, 0.0)])
    return layout, landmarks
