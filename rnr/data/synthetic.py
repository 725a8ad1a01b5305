"""Embedded procedural indoor scenes: RGB-D sequences in ScanNet's export layout, so that a fresh
clone runs end to end without a download.

A scene (:func:`make_scene`) is one to several furnished rooms (see :mod:`rnr.data.synthetic_geometry`)
textured with scikit-image's bundled images (:mod:`rnr.data.textures`) and rendered by ray casting
(:mod:`rnr.data.raycast`).  :func:`make_trajectory` walks a camera through every room and its doors,
:func:`apply_depth_noise` turns rendered depth into Kinect-like depth, and :func:`generate_scene`
writes it all with :class:`~rnr.data.scannet_layout.ExportWriter` plus ``scene.json``.

Conventions: metres; world right-handed, z up, floor at z = 0; camera OpenCV axes (x right, y down,
z forward); poses are camera-to-world ``T_wc`` [4, 4] float64; depth is z-depth.  Everything random
comes from ``numpy.random.Generator`` streams derived from the scene seed only.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage
from skimage.graph import MCP_Geometric
from tqdm import tqdm

from rnr.config import SyntheticConfig
from rnr.data.raycast import Cell, Primitive, Renderer, Shading
from rnr.data.scannet_layout import ExportWriter, SceneIntrinsics
from rnr.data.synthetic_geometry import Landmark, Layout, make_corridor, make_laboratory, make_layout
from rnr.data.textures import Materials, sample_material
from rnr.io.atomic import atomic_write_json

KINDS = ("random", "laboratory", "corridor")  # laboratory, corridor: the RNR-Nav environments (IV-C)
NAV_KINDS = ("laboratory", "corridor")
"""The two environments of Table III (recorded, replayed and navigated in this order)."""
INFLATE_M = 0.35  # the camera path keeps this far from walls and obstacle footprints
_GRID_M = 0.05  # resolution of the path-planning grid
_STREAMS = {"layout": 0, "trajectory": 1, "noise": 2, "invalid": 3, "environment": 4}


def _rng(seed: int, stream: str) -> np.random.Generator:
    """The named random stream of a scene seed."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_STREAMS[stream],)))


def intrinsics_matrix(cfg: SyntheticConfig) -> np.ndarray:
    """K [3, 3] of the synthetic camera."""
    return np.array([[cfg.fx, 0, cfg.cx], [0, cfg.fy, cfg.cy], [0, 0, 1.0]])


@dataclass
class Scene:
    """Geometry and appearance of one synthetic scene; ``camera_height`` is its trajectory's height;
    ``landmarks``: the named goal poses of an RNR-Nav environment (empty for kind ``random``)."""

    layout: Layout
    materials: Materials
    shading: Shading
    camera_height: float
    seed: int
    kind: str
    landmarks: tuple[Landmark, ...] = field(default=())

    @functools.cached_property
    def renderer(self) -> Renderer:
        lay, cells = self.layout, []
        for i, r in enumerate(lay.rooms):
            x0, y0, x1, y1 = r.interior
            cells.append(Cell((x0, y0, 0.0), (x1, y1, lay.height), (r.wall_mat,) * 4 + (r.floor_mat, r.ceiling_mat,
                                                                                        r.wall_mat), i, ()))
        for k, d in enumerate(lay.doors):
            lo, hi = d.passage()
            a, b = d.rooms
            ka, kb = [j for j in range(3) if j != d.axis]
            rect = (float(lo[ka]), float(hi[ka]), float(lo[kb]), float(hi[kb]))
            low, high, me = 2 * d.axis, 2 * d.axis + 1, len(lay.rooms) + k
            ra = lay.rooms[a]
            cells[a] = _with_portal(cells[a], (high, *rect, me))
            cells[b] = _with_portal(cells[b], (low, *rect, me))
            cells.append(Cell(tuple(lo), tuple(hi), (ra.wall_mat,) * 4 + (ra.floor_mat, ra.wall_mat, ra.wall_mat),
                              -1, ((high, *rect, b), (low, *rect, a))))
        prims = [Primitive(o.kind, o.lo, o.hi, o.mats, o.room) for o in lay.obstacles]
        return Renderer(cells, prims, self.materials, self.shading)

    def render(self, T_wc: np.ndarray, K: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free RGB uint8 ``[H, W, 3]`` and z-depth float32 ``[H, W]`` (metres, 0 = miss) seen from
        ``T_wc`` [4, 4] with intrinsics ``K`` [3, 3]; ValueError if the camera is not in a room or door."""
        return self.renderer.render(T_wc, K, width, height)

    def is_free(self, xy: np.ndarray, radius: float = 0.0) -> np.ndarray:
        """[...] whether discs of ``radius`` at floor points ``xy`` [..., 2] are clear of walls and obstacles."""
        return self.layout.is_free(xy, radius)

    def occupancy_grid(self, resolution: float = 0.05, inflate: float = 0.0) -> tuple[np.ndarray, tuple[float, float]]:
        """Occupied cells ``[U, V]`` (u along x) and the grid's origin corner ``(x0, y0)``."""
        return self.layout.occupancy_grid(resolution, inflate)

    def metadata(self) -> dict:
        """JSON-serialisable rooms, doors, walls, obstacles, bounds, heights and lighting (and the
        landmarks, when the scene has them)."""
        s = self.shading
        out = {**self.layout.metadata(), "camera_height": round(self.camera_height, 4),
               "light": [round(x, 4) for x in s.light], "ambient": round(s.ambient, 4),
               "skirting_height": round(s.skirt_h, 4), "rail": [round(x, 4) for x in s.rail]}
        if self.landmarks:
            out["landmarks"] = [m.metadata() for m in self.landmarks]
        return out

    def landmark(self, name: str) -> Landmark:
        """The landmark called ``name``; ValueError naming the known ones otherwise."""
        for m in self.landmarks:
            if m.name == name:
                return m
        raise ValueError(f"scene {self.kind} {self.seed}: no landmark {name!r}; "
                         f"known: {', '.join(m.name for m in self.landmarks) or 'none'}")


def _with_portal(cell: Cell, portal: tuple) -> Cell:
    return Cell(cell.lo, cell.hi, cell.mats, cell.room, cell.portals + (portal,))


def make_scene(cfg: SyntheticConfig, seed: int, kind: str = "random") -> Scene:
    """A procedural scene of ``cfg.min_rooms..cfg.max_rooms`` furnished rooms, from ``seed`` alone."""
    if kind not in KINDS:
        raise ValueError(f"unknown synthetic scene kind {kind!r}; implemented: {', '.join(KINDS)}")
    if kind != "random":
        return _make_environment(cfg, seed, kind)
    rng = _rng(seed, "layout")
    materials = Materials()
    n_rooms = int(rng.integers(cfg.min_rooms, cfg.max_rooms + 1))
    layout = make_layout(rng, materials, n_rooms, cfg.camera_height_max)
    az, el = rng.uniform(0, 2 * math.pi), math.radians(rng.uniform(25, 60))
    rail = rng.uniform(0.9, 1.0)
    half = rng.uniform(0.025, 0.045)
    shading = Shading(light=(math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)),
                      ambient=float(rng.uniform(0.5, 0.7)), skirt_h=float(rng.uniform(0.08, 0.12)),
                      skirt_mat=sample_material(materials, rng, "skirting"), rail=(rail - half, rail + half),
                      rail_mat=sample_material(materials, rng, "rail"))
    height = float(rng.uniform(cfg.camera_height_min, cfg.camera_height_max))
    return Scene(layout, materials, shading, height, seed, kind)


def _make_environment(cfg: SyntheticConfig, seed: int, kind: str) -> Scene:
    """The RNR-Nav environment ``kind`` (laboratory or corridor) with its landmarks, from ``seed`` alone
    (its own random stream: kind ``random`` is untouched by it)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_STREAMS["environment"], KINDS.index(kind))))
    materials = Materials()
    layout, landmarks = (make_laboratory if kind == "laboratory" else make_corridor)(rng, materials)
    az, el = rng.uniform(0, 2 * math.pi), math.radians(rng.uniform(35, 65))
    rail = rng.uniform(0.9, 1.0)
    half = rng.uniform(0.025, 0.045)
    shading = Shading(light=(math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)),
                      ambient=float(rng.uniform(0.55, 0.7)), skirt_h=float(rng.uniform(0.08, 0.12)),
                      skirt_mat=sample_material(materials, rng, "skirting"), rail=(rail - half, rail + half),
                      rail_mat=sample_material(materials, rng, "rail"))
    height = float(rng.uniform(cfg.camera_height_min, min(cfg.camera_height_max, layout.height - 0.4)))
    return Scene(layout, materials, shading, height, seed, kind, tuple(landmarks))


# --------------------------------------------------------------------------- depth noise


def apply_depth_noise(depth_m: np.ndarray, cfg: SyntheticConfig, rng: np.random.Generator) -> np.ndarray:
    """Kinect-like depth from noise-free z-depth ``depth_m`` [H, W] (0 = miss): Gaussian noise of std
    ``cfg.depth_noise * z^2``, millimetre quantisation, holes with probability ``cfg.edge_hole_prob``
    on the far side of depth discontinuities, 0 beyond ``cfg.max_depth_m``.  Float32 metres [H, W]."""
    z = np.asarray(depth_m, np.float32)
    far = np.zeros(z.shape, bool)  # pixels next to a much nearer one (the occlusion edge's far side)
    step = z * np.float32(1.05) + np.float32(0.02)  # a neighbour beyond this is across a discontinuity
    for a, b in ((np.s_[:, 1:], np.s_[:, :-1]), (np.s_[1:], np.s_[:-1])):
        far[a] |= z[a] > step[b]
        far[b] |= z[b] > step[a]
    noisy = z + rng.standard_normal(z.shape, dtype=np.float32) * (np.float32(cfg.depth_noise) * z * z)
    noisy = np.round(noisy * 1000) / np.float32(1000)
    edge = np.flatnonzero(far)
    noisy.reshape(-1)[edge[rng.random(edge.size) < cfg.edge_hole_prob]] = 0
    noisy[(z <= 0) | (noisy <= 0) | (noisy > cfg.max_depth_m)] = 0
    return noisy


# --------------------------------------------------------------------------- camera trajectory


def _smooth_noise(rng: np.random.Generator, n: int, sigma: float) -> np.ndarray:
    """[n] Gaussian-filtered white noise with unit standard deviation (``sigma`` in samples)."""
    x = ndimage.gaussian_filter1d(rng.standard_normal(n + int(8 * sigma)), sigma, mode="wrap")[:n]
    k = np.exp(-0.5 * (np.arange(-int(4 * sigma), int(4 * sigma) + 1) / sigma) ** 2)
    return x / np.sqrt(np.sum((k / k.sum()) ** 2))


def _resample(path: np.ndarray, step: float) -> np.ndarray:
    """Points [M, 2] every ``step`` metres along the polyline ``path`` [K, 2]."""
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    q = np.arange(0, s[-1] + 1e-9, step)
    return np.stack([np.interp(q, s, path[:, 0]), np.interp(q, s, path[:, 1])], axis=1)


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def _plan_path(scene: Scene, rng: np.random.Generator, length: float) -> np.ndarray:
    """A smooth floor path [M, 2] (0.05 m spacing) at least ``length`` long (when the scene allows it)
    visiting every room (in a depth-first order through the doors), then wandering on."""
    clear, (x0, y0) = scene.layout.clearance_grid(_GRID_M)
    free = clear > INFLATE_M
    labels, n = ndimage.label(free, structure=np.ones((3, 3)))
    if n == 0:
        raise ValueError(f"scene {scene.seed}: no free floor for the camera")
    main = labels == np.argmax(np.bincount(labels.ravel())[1:]) + 1
    cost = np.where(main, 1 + 6 * np.exp(-(clear - INFLATE_M) / 0.4), np.inf)  # keeps to open floor
    centres = np.stack([x0 + (np.nonzero(main)[0] + 0.5) * _GRID_M, y0 + (np.nonzero(main)[1] + 0.5) * _GRID_M], 1)
    cells = np.stack(np.nonzero(main), axis=1)
    room_of = np.full(len(cells), -1)
    for i, r in enumerate(scene.layout.rooms):
        ix0, iy0, ix1, iy1 = r.interior
        room_of[(centres[:, 0] > ix0) & (centres[:, 0] < ix1) & (centres[:, 1] > iy0) & (centres[:, 1] < iy1)] = i
    rooms = [i for i in range(len(scene.layout.rooms)) if (room_of == i).any()]
    neighbours = {i: {j for d in scene.layout.doors for j in d.rooms if i in d.rooms and j != i} for i in rooms}
    order, stack = [], [int(rng.choice(rooms))]
    while stack:  # depth-first tour of the rooms
        i = stack.pop()
        if i not in order:
            order.append(i)
            stack += sorted((neighbours[i] & set(rooms)) - set(order), reverse=True)

    open_space = clear[main]

    def waypoint(room: int, prev: np.ndarray | None) -> np.ndarray:
        """A cell of ``room`` well clear of obstacles, far from ``prev``."""
        inside = room_of == room
        pool = np.flatnonzero(inside & (open_space >= min(0.9, 0.7 * open_space[inside].max())))
        cand = cells[rng.choice(pool, 12)]
        if prev is None:
            return cand[0]
        return cand[np.argmax(np.linalg.norm(cand - prev, axis=1))]

    points = [waypoint(order[0], None)]
    pieces, room, queue = [], order[0], order[1:]
    while True:
        if queue:
            room = queue.pop(0)
        elif rng.uniform() < 0.5 and neighbours[room] & set(rooms):
            room = int(rng.choice(sorted(neighbours[room] & set(rooms))))
        nxt = waypoint(room, points[-1])
        mcp = MCP_Geometric(cost)
        mcp.find_costs([tuple(points[-1])], [tuple(nxt)])
        pieces.append(np.array(mcp.traceback(tuple(nxt)))[1:])
        points.append(nxt)
        raw = np.concatenate([points[:1]] + pieces)
        dense = _resample(np.stack([x0 + (raw[:, 0] + 0.5) * _GRID_M, y0 + (raw[:, 1] + 0.5) * _GRID_M], 1), 0.05)
        smooth = ndimage.gaussian_filter1d(dense, 6.0, axis=0, mode="nearest")
        bad = ~scene.layout.is_free(smooth, 0.2)
        smooth[bad] = dense[bad]  # where smoothing cut a corner too close to something
        if _length(smooth) >= length or len(pieces) > 200:
            return smooth


def _towards_room_centre(scene: Scene, pos: np.ndarray) -> np.ndarray:
    """Vectors [N, 2] from floor points ``pos`` [N, 2] towards the centre of the room each is in (in a
    door: the room last seen), of length 1, shrinking within 0.5 m of the centre."""
    rects = np.array([r.interior for r in scene.layout.rooms])
    inside = ((pos[:, :1] >= rects[:, 0]) & (pos[:, :1] <= rects[:, 2]) & (pos[:, 1:] >= rects[:, 1])
              & (pos[:, 1:] <= rects[:, 3]))
    room = np.where(inside.any(1), inside.argmax(1), -1)
    centres = (rects[:, :2] + rects[:, 2:]) / 2
    for i in np.flatnonzero(room < 0):
        room[i] = room[i - 1] if i else int(np.argmin(np.linalg.norm(centres - pos[0], axis=1)))
    v = centres[room] - pos
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 0.5)


def make_trajectory(scene: Scene, cfg: SyntheticConfig, rng: np.random.Generator) -> np.ndarray:
    """``cfg.frames_per_scene`` camera-to-world poses [N, 4, 4] along a walk through the scene's rooms and
    doors, ``cfg.step_m`` apart: heading along the path with sway and occasional look-arounds, height
    ``scene.camera_height`` plus a small bob, roll and pitch jitter of std ``cfg.tilt_jitter_deg``
    (pitch centred a few degrees down).  The camera stays > 0.2 m from every wall and obstacle."""
    n = cfg.frames_per_scene
    path = _resample(_plan_path(scene, rng, (n - 1) * cfg.step_m), cfg.step_m)
    if len(path) < n:  # a scene too cramped for the whole walk: go back along it
        path = np.concatenate([path, path[::-1][1:]] * math.ceil(n / max(len(path) - 1, 1)))
    pos = path[:n]
    ahead = path[np.minimum(np.arange(n) + max(1, round(0.8 / cfg.step_m)), len(path) - 1)] - pos
    ahead /= np.maximum(np.linalg.norm(ahead, axis=1, keepdims=True), 1e-9)
    ahead += 0.5 * _towards_room_centre(scene, pos)  # look into the room rather than along its walls
    for i in np.flatnonzero(np.linalg.norm(ahead, axis=1) < 1e-6):  # standing still: keep the heading
        ahead[i] = ahead[i - 1] if i else (1.0, 0.0)
    yaw = np.unwrap(np.arctan2(ahead[:, 1], ahead[:, 0]))
    yaw = ndimage.gaussian_filter1d(yaw, 5.0, mode="nearest") + math.radians(8) * _smooth_noise(rng, n, 10.0)
    frames = np.arange(n)
    for _ in range(rng.poisson(n / 120)):  # look-arounds
        c, width = rng.uniform(0, n), rng.uniform(8, 16)
        yaw += math.radians(rng.uniform(35, 80)) * rng.choice([-1, 1]) * np.exp(-0.5 * ((frames - c) / width) ** 2)
    jitter = math.radians(cfg.tilt_jitter_deg)
    pitch = -math.radians(rng.uniform(3, 8)) + jitter * _smooth_noise(rng, n, 4.0)
    roll = jitter * _smooth_noise(rng, n, 4.0)
    s = frames * cfg.step_m
    z = scene.camera_height + 0.012 * np.sin(2 * math.pi * s / 0.7 + rng.uniform(0, 2 * math.pi))
    return poses_from_angles(np.column_stack([pos, z]), yaw, pitch, roll)


def poses_from_angles(pos: np.ndarray, yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Camera-to-world [N, 4, 4] at ``pos`` [N, 3]: optical axis at heading ``yaw`` (from +x towards +y),
    tilted up by ``pitch`` and rolled by ``roll`` about itself (radians, [N] each)."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    zero, one = np.zeros_like(yaw), np.ones_like(yaw)
    level = np.stack([np.stack([sy, -cy, zero], -1), np.stack([zero, zero, -one], -1),
                      np.stack([cy, sy, zero], -1)], axis=-1)  # columns: right, down, forward
    cp, sp, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    rx = np.stack([np.stack([one, zero, zero], -1), np.stack([zero, cp, -sp], -1), np.stack([zero, sp, cp], -1)], 1)
    rz = np.stack([np.stack([cr, -sr, zero], -1), np.stack([sr, cr, zero], -1), np.stack([zero, zero, one], -1)], 1)
    T = np.tile(np.eye(4), (len(yaw), 1, 1))
    T[:, :3, :3] = level @ rx @ rz
    T[:, :3, 3] = pos
    return T


# --------------------------------------------------------------------------- writing a scene


def invalid_frames(cfg: SyntheticConfig, n: int, rng: np.random.Generator) -> list[int]:
    """Sorted ids of the frames written with a -inf pose (at least one when the fraction is > 0, n >= 20)."""
    count = round(cfg.invalid_pose_fraction * n)
    if cfg.invalid_pose_fraction > 0 and n >= 20:
        count = max(count, 1)
    return sorted(int(i) for i in rng.choice(n, count, replace=False))


def generate_scene(cfg: SyntheticConfig, seed: int, out_dir: Path, kind: str = "random") -> dict:
    """Write one synthetic scene to ``out_dir`` in ScanNet's export layout (``color/``, ``depth/``,
    ``pose/``, ``intrinsic/``) plus ``scene.json``; every file atomically, frames left by an earlier,
    longer run removed.  Returns ``{"frames", "seconds", "invalid_frames"}`` (invalid: a count)."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    scene = make_scene(cfg, seed, kind)
    poses = make_trajectory(scene, cfg, _rng(seed, "trajectory"))
    noise = _rng(seed, "noise")
    invalid = invalid_frames(cfg, len(poses), _rng(seed, "invalid"))
    K = intrinsics_matrix(cfg)
    size = (cfg.width, cfg.height)
    writer = ExportWriter(out_dir, SceneIntrinsics(K, K, size, size, np.eye(4), np.eye(4), 1000.0), cfg.jpeg_quality)
    for sub, suffix in (("color", ".jpg"), ("depth", ".png"), ("pose", ".txt")):  # frames of a longer, older run
        for stale in (out_dir / sub).glob(f"*{suffix}"):
            if stale.stem.isdigit() and int(stale.stem) >= len(poses):
                stale.unlink()
    bad = set(invalid)
    for i in tqdm(range(len(poses)), desc=out_dir.name, unit="frame", leave=False):
        rgb, depth = scene.render(poses[i], K, cfg.width, cfg.height)
        raw = np.rint(apply_depth_noise(depth, cfg, noise) * 1000).astype(np.uint16)
        writer.write_frame(i, rgb, raw, np.full((4, 4), -np.inf) if i in bad else poses[i])
    atomic_write_json(out_dir / "scene.json", {"seed": seed, "kind": kind, "frames": len(poses),
                                               "invalid_frames": invalid, "metadata": scene.metadata()})
    return {"frames": len(poses), "seconds": round(time.perf_counter() - t0, 3), "invalid_frames": len(invalid)}
