"""``resize``: every kept frame resampled to fx = fy = ``focal``, colour registered to depth, in a
z-up world with the floor at z = 0.

The output camera looks through the *depth* camera (depth is the geometry; the paper's maps are
built from it): same optical centre and principal ray, focal length ``focal``, image
``floor(W_d * focal / fx_d) - 2 * crop`` wide (ScanNet's 640x480 depth at fx ~ 577 gives
102 x 137 with the default 2-pixel crop; the paper quotes 102 x 134).  The crop drops the
border rows and columns where nearest/bilinear sampling straddles the image edge and where
real sensors' registered colour is undefined.

* Depth is sampled nearest-neighbour (never blended across edges), in millimetres.
* Colour is first area-downsampled to about the output scale (no aliasing), then sampled
  bilinearly where each output pixel's 3D point lands in the colour camera.  With identity
  depth-to-colour extrinsics (ScanNet's exports, the fixture) that is a fixed per-scene map; with
  a real baseline the map is recomputed per frame from the depth.
* ``up: z`` keeps the world's up axis and only finds the floor height; ``up: auto`` estimates
  gravity first (:mod:`rnr.data.gravity`).  Poses become ``T_align @ T_wc``.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from rnr.config import Config, ResizeConfig
from rnr.data.gravity import alignment_transform, estimate_floor, estimate_up
from rnr.data.scannet import SceneReader, check_registration, open_scene
from rnr.data.scannet_layout import SceneIntrinsics
from rnr.data.store import SceneFrames, save_scene
from rnr.errors import DataError
from rnr.io.atomic import atomic_write_json


@dataclass
class ResizedCamera:
    """The output pinhole camera: ``K [3, 3]`` and image size ``(W, H)``."""

    K: np.ndarray
    size: tuple[int, int]


MAX_RESIZED_PIXELS = 1 << 24
"""Largest resized image (W * H): a guard against a depth focal length near 0."""


def resized_camera(K_depth: np.ndarray, depth_size: tuple[int, int], focal: float, crop: int) -> ResizedCamera:
    """The camera with fx = fy = ``focal`` covering the depth camera's view less ``crop`` pixels a side."""
    fx, fy = float(K_depth[0, 0]), float(K_depth[1, 1])
    if not (np.isfinite(fx) and np.isfinite(fy) and fx > 0 and fy > 0 and np.all(np.isfinite(K_depth[:2, 2]))):
        raise DataError(f"resize: depth intrinsics fx {fx:g}, fy {fy:g}, cx {K_depth[0, 2]:g}, cy {K_depth[1, 2]:g} "
                        f"are not a camera (focal lengths must be finite and positive)")
    sx, sy = focal / fx, focal / fy
    width = int(np.floor(depth_size[0] * sx)) - 2 * crop
    height = int(np.floor(depth_size[1] * sy)) - 2 * crop
    if width < 8 or height < 8:
        raise DataError(f"resize: focal {focal} with crop {crop} leaves a {width}x{height} image")
    if width * height > MAX_RESIZED_PIXELS:
        raise DataError(f"resize: focal {focal} for a {depth_size[0]}x{depth_size[1]} depth camera of fx {fx:g}, "
                        f"fy {fy:g} makes a {width}x{height} image (a wrong depth focal length?)")
    K = np.array([[focal, 0.0, (K_depth[0, 2] + 0.5) * sx - 0.5 - crop],
                  [0.0, focal, (K_depth[1, 2] + 0.5) * sy - 0.5 - crop],
                  [0.0, 0.0, 1.0]])
    return ResizedCamera(K=K, size=(width, height))


def pixel_rays(cam: ResizedCamera) -> np.ndarray:
    """``[H, W, 3]`` rays (x, y, 1) of the output pixels in the camera frame."""
    w, h = cam.size
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    return np.stack([(u - cam.K[0, 2]) / cam.K[0, 0], (v - cam.K[1, 2]) / cam.K[1, 1], np.ones_like(u)], -1)


def _to_pixels(points: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    z = np.where(points[..., 2] > 1e-6, points[..., 2], np.nan)
    return ((K[0, 0] * points[..., 0] / z + K[0, 2]).astype(np.float32),
            (K[1, 1] * points[..., 1] / z + K[1, 2]).astype(np.float32))


class FrameResampler:
    """Resamples one scene's frames into a :class:`ResizedCamera` (colour registered to depth)."""

    def __init__(self, intr: SceneIntrinsics, cfg: ResizeConfig):
        self.cfg = cfg
        self.intr = intr
        self.cam = resized_camera(np.asarray(intr.K_depth), tuple(intr.depth_size), cfg.focal, cfg.crop_px)
        self.rays = pixel_rays(self.cam)
        self.depth_map = _to_pixels(self.rays, np.asarray(intr.K_depth))
        # colour is pre-shrunk by INTER_AREA to about the output scale, then sampled bilinearly
        Kc = np.asarray(intr.K_color, dtype=np.float64)
        wc, hc = intr.color_size
        scale = min(1.0, cfg.focal / Kc[0, 0])
        self.color_small = (max(1, round(wc * scale)), max(1, round(hc * scale)))
        sx, sy = self.color_small[0] / wc, self.color_small[1] / hc
        self.Kc_small = np.array([[Kc[0, 0] * sx, 0.0, (Kc[0, 2] + 0.5) * sx - 0.5],
                                  [0.0, Kc[1, 1] * sy, (Kc[1, 2] + 0.5) * sy - 0.5],
                                  [0.0, 0.0, 1.0]])
        self.T_cd = np.asarray(intr.T_color_depth, dtype=np.float64)
        self.rigid_identity = np.allclose(self.T_cd, np.eye(4), atol=1e-6)
        if self.rigid_identity:
            self.color_map = _to_pixels(self.rays, self.Kc_small)

    def depth(self, depth_raw: np.ndarray) -> np.ndarray:
        """``[H, W]`` uint16 millimetres from a raw depth image (nearest sampling)."""
        metres = depth_raw.astype(np.float32) / float(self.intr.depth_shift)
        out = cv2.remap(metres, *self.depth_map, interpolation=cv2.INTER_NEAREST,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        out[~np.isfinite(out) | (out > self.cfg.max_depth_m) | (out < 0)] = 0
        return np.round(out * 1000.0).astype(np.uint16)

    def color(self, color_rgb: np.ndarray, depth_mm: np.ndarray) -> np.ndarray:
        """``[H, W, 3]`` uint8 colour registered to the resized depth ``depth_mm``."""
        if self.color_small != tuple(self.intr.color_size):
            color_rgb = cv2.resize(color_rgb, self.color_small, interpolation=cv2.INTER_AREA)
        if self.rigid_identity:
            maps = self.color_map
        else:
            z = np.where(depth_mm > 0, depth_mm / 1000.0, 3.0)[..., None]  # holes: assume 3 m
            pts = self.rays * z
            pts = pts @ self.T_cd[:3, :3].T + self.T_cd[:3, 3]
            maps = _to_pixels(pts, self.Kc_small)
        return cv2.remap(color_rgb, *maps, interpolation=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)


def check_frame(reader: SceneReader, i: int, color: np.ndarray, depth: np.ndarray) -> None:
    """Image sizes must match the scene's intrinsics (a wrong-size frame is an error naming it)."""
    wc, hc = reader.intrinsics.color_size
    wd, hd = reader.intrinsics.depth_size
    if color.shape[:2] != (hc, wc):
        raise DataError(f"{reader.path} frame {i}: colour is {color.shape[1]}x{color.shape[0]}, "
                        f"the scene's intrinsics say {wc}x{hc}")
    if depth.shape != (hd, wd):
        raise DataError(f"{reader.path} frame {i}: depth is {depth.shape[1]}x{depth.shape[0]}, "
                        f"the scene's intrinsics say {wd}x{hd}")


def map_frame_indices(n: int, fraction: float) -> np.ndarray:
    """Indices of ``round(fraction * n)`` (at least 1) frames spread uniformly over ``n``."""
    m = min(n, max(1, int(round(fraction * n))))
    return np.unique(np.linspace(0, n - 1, m).round().astype(np.int64))


def resize_scene(entry: dict[str, Any], up: str, cfg: ResizeConfig, out_path: Path) -> dict[str, Any]:
    """Resize one manifest scene and write ``out_path``; returns its index entry."""
    t0 = time.perf_counter()
    scene = resized_scene(entry, up, cfg)
    save_scene(out_path, scene)
    seconds = time.perf_counter() - t0
    return {"name": entry["name"], "file": out_path.name, "frames": len(scene), "map_frames": len(scene.map_frames),
            "size": [scene.rgb.shape[2], scene.rgb.shape[1]], "gravity": scene.info["gravity"],
            "seconds": round(seconds, 3)}


def resized_scene(entry: dict[str, Any], up: str, cfg: ResizeConfig) -> SceneFrames:
    """One manifest scene (``entry``: name, root, format, kept frame ids) resized in memory: frames at fx = fy =
    ``cfg.focal`` [N, H, W], colour registered to depth, poses in the z-up, floor-at-0 world (``up``: z or auto),
    its uniformly sampled map frames; ``info["gravity"]`` says how the world was aligned."""
    reader = open_scene(Path(entry["root"]), entry["name"])
    check_registration(reader)
    resampler = FrameResampler(reader.intrinsics, cfg)
    ids = entry["frames"]
    w, h = resampler.cam.size
    rgb = np.empty((len(ids), h, w, 3), np.uint8)
    depth = np.empty((len(ids), h, w), np.uint16)
    poses = np.empty((len(ids), 4, 4), np.float64)
    for k, i in enumerate(tqdm(ids, desc=f"resize {entry['name']}", unit="frame", leave=False)):
        color_full, depth_full = reader.read_color(i), reader.read_depth(i)
        check_frame(reader, i, color_full, depth_full)
        depth[k] = resampler.depth(depth_full)
        rgb[k] = resampler.color(color_full, depth[k])
        poses[k] = reader.read_pose(i)
    gravity = align_to_floor(depth, poses, resampler.cam.K, up, cfg, entry["name"])
    T_align = np.asarray(gravity.pop("T_align"))
    poses = T_align[None] @ poses
    return SceneFrames(
        name=entry["name"], rgb=rgb, depth=depth, poses=poses, K=resampler.cam.K,
        frame_ids=np.asarray(ids, np.int64), map_frames=map_frame_indices(len(ids), cfg.map_fraction),
        T_align=T_align, info={"source_root": entry["root"], "format": entry["format"], "gravity": gravity},
    )


def align_to_floor(depth_mm: np.ndarray, poses: np.ndarray, K: np.ndarray, up: str, cfg: ResizeConfig,
                   name: str) -> dict[str, Any]:
    """Gravity (``up: auto``) or +z (``up: z``), the floor height, and ``T_align`` for one scene."""
    sel = np.unique(np.linspace(0, len(poses) - 1, min(cfg.gravity_frames, len(poses))).round().astype(int))
    depths = [depth_mm[i].astype(np.float32) / 1000.0 for i in sel]
    frames = [poses[i] for i in sel]
    result: dict[str, Any] = {"mode": up}
    try:
        if up == "auto":
            est = estimate_up(depths, K, frames)
            up_vec = np.asarray(est.up, np.float64)
            result.update(method=est.method, support=float(est.support),
                          trajectory_angle_deg=_maybe_float(est.trajectory_angle_deg),
                          camera_angle_deg=_maybe_float(est.camera_angle_deg))
        else:
            up_vec = np.array([0.0, 0.0, 1.0])
        floor_height, floor_note = _find_floor(depths, K, frames, up_vec, up, cfg)
    except DataError as err:
        raise DataError(f"scene {name} ({len(sel)} frames): {err}") from None
    T_align = alignment_transform(up_vec, floor_height)
    result.update(up=[round(float(x), 6) for x in up_vec], floor_height=round(floor_height, 4),
                  T_align=T_align.tolist(), **floor_note)
    return result


def _find_floor(depths: list[np.ndarray], K: np.ndarray, poses: list[np.ndarray], up_vec: np.ndarray, up: str,
                cfg: ResizeConfig) -> tuple[float, dict[str, Any]]:
    """Floor height along ``up_vec`` (see :func:`estimate_floor`); with ``up: z`` and no floor in view
    at all, the world's z = 0 is kept and the note says so."""
    try:
        floor = estimate_floor(depths, K, poses, up_vec, near_range_m=cfg.floor_range_m, far_range_m=cfg.max_depth_m)
    except DataError as err:
        if up != "z":
            raise
        return 0.0, {"floor_note": f"floor not observed, z = 0 kept ({err})"}
    return float(floor.height), {"floor_support": round(float(floor.support), 4),
                                 "camera_height_median": _maybe_float(floor.camera_height_median)}


def _maybe_float(x: Any) -> float | None:
    return None if x is None else round(float(x), 4)


def _resize_job(args: tuple[dict[str, Any], str, ResizeConfig, Path]) -> dict[str, Any]:
    return resize_scene(*args)


def resize_all(cfg: Config, manifest: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """Resize every scene of the manifest into ``out_dir/<split>/<scene>.npz``; writes ``index.json``."""
    t0 = time.perf_counter()
    index: dict[str, Any] = {"focal": cfg.resize.focal, "splits": {}}
    jobs, where = [], []
    for split_name, split in manifest["splits"].items():
        for entry in split["scenes"]:
            up = entry.get("up", split.get("up"))  # per scene since data.train may mix sources
            jobs.append((entry, up, cfg.resize, out_dir / split_name / f"{entry['name']}.npz"))
            where.append(split_name)
        index["splits"][split_name] = {"scenes": []}
    workers = min(cfg.resize.workers, len(jobs))
    if workers <= 1:
        results = [_resize_job(job) for job in tqdm(jobs, desc="resize", unit="scene")]
    else:
        with ProcessPoolExecutor(workers) as pool:
            results = list(tqdm(pool.map(_resize_job, jobs), total=len(jobs), desc="resize", unit="scene"))
    for split_name, result in zip(where, results, strict=True):
        index["splits"][split_name]["scenes"].append(result)
    frames = sum(r["frames"] for r in results)
    index["summary"] = {"scenes": len(results), "frames": frames}
    atomic_write_json(out_dir / "index.json", _without_times(index))  # a DVC output: same frames, same hash
    index["summary"]["seconds"] = round(time.perf_counter() - t0, 2)
    return index


def _without_times(index: dict[str, Any]) -> dict[str, Any]:
    """``index`` without its wall times (they go to the stage's metrics, not into the cached output)."""
    out = dict(index, splits={})
    for name, split in index["splits"].items():
        out["splits"][name] = dict(split, scenes=[{k: v for k, v in s.items() if k != "seconds"}
                                                  for s in split["scenes"]])
    return out
