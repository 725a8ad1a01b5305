"""The mapping drive of an RNR-Nav environment, recorded as a Jackal would record it (a ROS 2 bag), and
the way back from such a bag (simulated or from a real robot) to resized frames that build a map.

:func:`record_mapping_run` drives the simulated robot (:mod:`rnr.navigation.sim`) over the whole
floor: it visits viewpoints ``cfg.navigation.sim.mapping_grid_m`` apart (nearest first, along shortest
paths that keep the robot's circumscribed radius plus the safety margin from everything), turns a
full circle at each, and records ``cfg.navigation.sim.mapping_frames`` frames spread evenly over the
drive (a radian of turning counts as 0.25 m of travel).  It writes ``<out>/bag/`` (rosbag2, see
:mod:`rnr.io.bags`) and ``<out>/environment.json`` (landmarks, occupancy ground truth, the scene).

:func:`bag_to_scene_frames` resamples read-back frames to fx = fy = focal with
:class:`rnr.data.resize.FrameResampler` and aligns them to a z-up, floor-at-0 world, giving a
:class:`~rnr.data.store.SceneFrames` that the mapping code takes as it is.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from scipy import ndimage
from skimage.graph import MCP_Geometric
from tqdm import tqdm

from rnr.config import Config, ResizeConfig
from rnr.data.resize import FrameResampler, align_to_floor, map_frame_indices
from rnr.data.scannet_layout import SceneIntrinsics
from rnr.data.store import SceneFrames
from rnr.data.synthetic import Scene, make_scene
from rnr.errors import DataError
from rnr.io.atomic import atomic_write_json
from rnr.io.bags import BagFrame, write_jackal_bag
from rnr.localization.pose import body_delta, wrap_angle
from rnr.navigation.sim import SimRobot, camera_pose

TURN_COST_M = 0.25  # metres of travel one radian of turning counts as, when spreading the frames
_GRID = 0.05  # planning grid of the drive, metres
_DENSE_M, _DENSE_RAD = 0.02, math.radians(2.0)  # spacing of the dense drive the frames are drawn from
START_STAMP_NS = 1_700_000_000_000_000_000


def drive_clearance(cfg: Config) -> float:
    """How far the drive keeps the robot's centre from everything: circumscribed radius + safety margin."""
    nav = cfg.navigation
    return math.hypot(nav.robot.robot_length / 2, nav.robot.robot_width / 2) + nav.occupancy.safety_margin


def coverage_drive(scene: Scene, cfg: Config) -> np.ndarray:
    """Dense robot poses [N, 3] (x, y, alpha) of a drive over the whole free floor: from the first
    landmark through viewpoints on a ``mapping_grid_m`` grid (nearest unvisited next), turning to
    each leg's heading in place, a full circle at every viewpoint, along shortest safe paths."""
    need = drive_clearance(cfg)
    clear, (x0, y0) = scene.layout.clearance_grid(_GRID)
    free = clear > need
    start = scene.landmarks[0].pose if scene.landmarks else None
    cells = np.argwhere(free)
    centres = np.stack([x0 + (cells[:, 0] + 0.5) * _GRID, y0 + (cells[:, 1] + 0.5) * _GRID], 1)
    if start is None:
        start = np.array([*centres[np.argmax(clear[free])], 0.0])
    s_cell = tuple(np.floor((start[:2] - (x0, y0)) / _GRID).astype(int))
    labels, _ = ndimage.label(free, structure=np.ones((3, 3)))
    region = labels == labels[s_cell]
    if not region[s_cell]:
        raise ValueError(f"{scene.kind} scene {scene.seed}: the drive's start {start[:2]} is not {need:.2f} m clear")
    step = cfg.navigation.sim.mapping_grid_m
    xb0, yb0, xb1, yb1 = scene.layout.bounds
    gx, gy = np.meshgrid(np.arange(xb0 + step / 2, xb1, step), np.arange(yb0 + step / 2, yb1, step), indexing="ij")
    views = []
    for p in np.stack([gx.ravel(), gy.ravel()], 1):  # each grid point moves to the clearest reachable cell near it
        near = np.flatnonzero(region[cells[:, 0], cells[:, 1]] & (np.abs(centres - p).max(1) <= step / 2))
        if len(near):
            views.append(cells[near[np.argmax(clear[cells[near, 0], cells[near, 1]])]])
    cost = np.where(region, 1.0 + 2.0 * np.exp(-(clear - need) / 0.3), np.inf)
    mcp = MCP_Geometric(cost)
    here, todo, legs = np.array(s_cell), [tuple(v) for v in views], []
    while todo:
        costs, _ = mcp.find_costs([tuple(here)])
        k = int(np.argmin([costs[v] for v in todo]))
        target = todo.pop(k)
        if not np.isfinite(costs[target]):
            continue
        legs.append(np.array(mcp.traceback(target)))
        here = np.array(target)
    poses = [np.asarray(start, np.float64)]

    def turn_to(alpha: float) -> None:
        a0 = poses[-1][2]
        d = float(wrap_angle(alpha - a0))
        for t in np.linspace(0, 1, max(2, math.ceil(abs(d) / _DENSE_RAD) + 1))[1:]:
            poses.append(np.array([poses[-1][0], poses[-1][1], a0 + t * d]))

    def spin() -> None:
        a0 = poses[-1][2]
        for t in np.linspace(0, 2 * math.pi, math.ceil(2 * math.pi / _DENSE_RAD) + 1)[1:]:
            poses.append(np.array([poses[-1][0], poses[-1][1], a0 + t]))

    spin()
    for leg in legs:
        xy = np.stack([x0 + (leg[:, 0] + 0.5) * _GRID, y0 + (leg[:, 1] + 0.5) * _GRID], 1)
        xy = np.concatenate([poses[-1][None, :2], xy])
        smooth = ndimage.gaussian_filter1d(xy, 3.0, axis=0, mode="nearest")
        bad = ~scene.is_free(smooth, need)
        smooth[bad] = xy[bad]
        s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(smooth, axis=0), axis=1))])
        if s[-1] < 1e-9:
            continue
        q = np.linspace(0, s[-1], max(2, math.ceil(s[-1] / _DENSE_M) + 1))
        dense = np.stack([np.interp(q, s, smooth[:, 0]), np.interp(q, s, smooth[:, 1])], 1)
        heading = np.arctan2(*np.gradient(dense, axis=0)[:, ::-1].T)
        turn_to(float(heading[0]))
        for p, a in zip(dense[1:], heading[1:], strict=True):
            last = poses[-1][2]
            poses.append(np.array([p[0], p[1], last + float(wrap_angle(a - last))]))
        spin()
    out = np.array(poses)
    out[:, 2] = wrap_angle(out[:, 2])
    return out


def frame_poses(drive: np.ndarray, n: int) -> np.ndarray:
    """``n`` poses [n, 3] spread evenly over the drive's travel plus ``TURN_COST_M`` per radian turned."""
    step = np.linalg.norm(np.diff(drive[:, :2], axis=0), axis=1)
    step += TURN_COST_M * np.abs(wrap_angle(np.diff(drive[:, 2])))
    s = np.concatenate([[0], np.cumsum(step)])
    idx = np.searchsorted(s, np.linspace(0, s[-1], n)).clip(0, len(drive) - 1)
    return drive[idx]


def record_mapping_run(kind: str, cfg: Config, seed: int, out_dir: Path | str, *, reverse: bool = False,
                       frames: int | None = None, robot_seed: int | None = None) -> dict:
    """Drive the simulated Jackal over environment ``kind`` and write ``out_dir/bag`` (rosbag2) and
    ``out_dir/environment.json``; returns a summary (frames, metres, bag bytes, seconds).

    The mapping drive is the coverage drive with ``navigation.sim.mapping_frames`` frames; a *localization*
    drive for replay is the same environment driven the other way (``reverse``) with fewer ``frames``
    and its own noise (``robot_seed``)."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    nav = cfg.navigation
    scene = make_scene(cfg.synthetic, seed, kind)
    drive = coverage_drive(scene, cfg)
    if reverse:
        drive = drive[::-1].copy()
        drive[:, 2] = wrap_angle(drive[:, 2] + np.pi)
    poses = frame_poses(drive, frames or nav.sim.mapping_frames)
    robot = SimRobot(scene, nav, seed if robot_seed is None else robot_seed, focal=nav.sim.record_focal, crop=0)
    robot.reset(poses[0])
    start = poses[0]
    mount = camera_pose(np.zeros(3), robot.tilt)

    def frames():
        for i, p in enumerate(tqdm(poses, desc=f"record {kind}", unit="frame", leave=False)):
            if i:
                r = robot.move(body_delta(robot.pose, p))
                if r.collided:
                    raise RuntimeError(f"{kind} mapping drive collided at frame {i} (pose {np.round(p, 3).tolist()})")
            rgb, depth = robot.observe()
            yield BagFrame(START_STAMP_NS + round(i * 1e9 / nav.sim.mapping_rate_hz), rgb, depth, robot.K,
                           body_delta(start, robot.odometry_pose), robot.T_wc)

    info = write_jackal_bag(out_dir / "bag", frames(), cfg.bags, T_base_camera=mount)
    occ, origin = scene.occupancy_grid(nav.occupancy.occupancy_resolution)
    travel = float(np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1).sum())
    atomic_write_json(out_dir / "environment.json", {
        "kind": kind, "seed": seed, "landmarks": [m.metadata() for m in scene.landmarks],
        "occupancy": {"resolution": nav.occupancy.occupancy_resolution, "origin": [round(float(v), 6) for v in origin],
                      "shape": list(occ.shape), "axes": "u along x, v along y; rows are u",
                      "rows": ["".join("1" if c else "0" for c in row) for row in occ]},
        "camera": {"K": robot.K.tolist(), "size": list(robot.size), "T_base_camera": mount.tolist()},
        "drive": {"frames": len(poses), "travel_m": round(travel, 3), "rate_hz": nav.sim.mapping_rate_hz},
        "scene": scene.metadata()})
    return {"kind": kind, "frames": info["frames"], "travel_m": round(travel, 2), "bag_bytes": info["bytes"],
            "seconds": round(time.perf_counter() - t0, 2)}


def _depth_K(f: BagFrame) -> np.ndarray:
    return np.asarray(f.K if f.K_depth is None else f.K_depth, np.float64)


def bag_to_scene_frames(frames: list[BagFrame], cfg: ResizeConfig, name: str, *, map_fraction: float = 1.0,
                        up: str = "z", T_align: np.ndarray | None = None) -> SceneFrames:
    """Resized frames (fx = fy = ``cfg.focal``, ``cfg.crop_px`` cropped) of a read-back bag, posed by
    its reference ``T_wc`` and aligned to a z-up world with the floor at 0 (``up``: z or auto), or by
    ``T_align`` (another part of the log's, e.g. its mapping drive's) without estimating anything;
    ``map_frames`` = a uniform ``map_fraction`` of them.  Depth with its own camera (``K_depth``: another
    resolution, the same optical centre) is the geometry, as in ``resize``: the output camera looks through
    it and colour is sampled where each depth pixel lands in the colour camera.  DataError when a frame has no
    pose or the frames' cameras differ."""
    if not frames:
        raise DataError(f"{name}: no frames")
    h, w = frames[0].depth.shape
    hc, wc = frames[0].rgb.shape[:2]
    K, K_depth = np.asarray(frames[0].K, np.float64), _depth_K(frames[0])
    for i, f in enumerate(frames):
        if f.T_wc is None:
            raise DataError(f"{name}: frame {i} (stamp {f.stamp_ns}) has no reference pose")
        if (f.depth.shape != (h, w) or f.rgb.shape[:2] != (hc, wc) or not np.allclose(f.K, K)
                or not np.allclose(_depth_K(f), K_depth)):
            raise DataError(f"{name}: frame {i} has another camera (colour {f.rgb.shape[:2]}, depth {f.depth.shape}, "
                            f"K {np.round(f.K, 3).tolist()}, depth K {np.round(_depth_K(f), 3).tolist()})")
    intr = SceneIntrinsics(K, K_depth, (wc, hc), (w, h), np.eye(4), np.eye(4), 1000.0)
    resampler = FrameResampler(intr, cfg)
    cw, ch = resampler.cam.size
    n = len(frames)
    rgb = np.empty((n, ch, cw, 3), np.uint8)
    depth = np.empty((n, ch, cw), np.uint16)
    for i, f in enumerate(frames):
        raw = np.rint(np.clip(f.depth, 0, 65.535) * 1000).astype(np.uint16)
        depth[i] = resampler.depth(raw)
        rgb[i] = resampler.color(f.rgb, depth[i])
    poses = np.stack([np.asarray(f.T_wc, np.float64) for f in frames])
    if T_align is None:
        gravity = align_to_floor(depth, poses, resampler.cam.K, up, cfg, name)
        T_align = np.asarray(gravity.pop("T_align"))
    else:
        gravity = {"mode": "given"}
        T_align = np.asarray(T_align, np.float64).copy()
    return SceneFrames(name=name, rgb=rgb, depth=depth, poses=T_align[None] @ poses, K=resampler.cam.K,
                       frame_ids=np.arange(n, dtype=np.int64), map_frames=map_frame_indices(n, map_fraction),
                       T_align=T_align, info={"source": "bag", "stamps_ns": [int(f.stamp_ns) for f in frames],
                                              "gravity": gravity})
