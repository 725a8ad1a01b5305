"""A real RGB-D scene (ScanNet layout) as a robot would have recorded it: a ROS 2 bag (rosbag2, MCAP).

:func:`record_scene_bag` writes the scene's frames the way a robot's drivers publish them, on the topics of
``cfg.real_bag.topics`` (:mod:`rnr.io.bags`): colour as ``sensor_msgs/Image`` (rgb8, bgr8) or
``sensor_msgs/CompressedImage`` (jpeg), depth as ``sensor_msgs/Image`` (16UC1 mm, 32FC1 m) at the colour's size
or at ``depth_scale`` of it (nearest-neighbour), a ``CameraInfo`` per camera (the depth camera's wherever
``topics.depth_camera_info_topic`` names one, as a driver publishes it), the wheel odometry
(``nav_msgs/Odometry``), the reference camera poses (``geometry_msgs/PoseStamped``, as a SLAM system would
publish them) and the camera mount on ``/tf_static``.

Gravity.  The scene's world may have any up axis (the HoloLens office's is y).  Wheel odometry lives in the
floor plane, so the recorder, standing in for the robot's wheels, estimates the floor from depth maps spread over
the whole scene (:func:`rnr.data.resize.align_to_floor` with ``up: auto``, as ``resize`` does) and integrates the
planar motion in it.  ``base_link`` is the camera's ground projection, heading along its optical axis; the mount
(``base_link`` -> camera) is the cameras' median height, pitch and roll.  The reference poses go into the bag
unchanged, in the scene's own world: the replay estimates gravity again from the log's depth and is told
nothing (:mod:`rnr.navigation.real_bag`).

Odometry (:func:`wheel_odometry`): each step's true body-frame motion, its travel scaled by
``1 + odometry_scale_error``, its turn off by ``odometry_yaw_drift_deg_per_m`` per metre travelled, plus
Gaussian noise of ``odometry_noise_xy`` m per axis and ``odometry_noise_yaw_deg`` per frame (seeded).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from rnr.config import Config, RealBagRecordConfig
from rnr.data.resize import align_to_floor
from rnr.data.scannet import SceneReader, open_scene
from rnr.errors import DataError
from rnr.geometry import is_valid_pose
from rnr.io.bags import BagFrame, write_jackal_bag
from rnr.localization.pose import CameraTilt, apply_delta, body_delta, camera_tilt, planar_pose, wrap_angle
from rnr.navigation.record import START_STAMP_NS
from rnr.navigation.sim import camera_pose


def wheel_odometry(truth: np.ndarray, cfg: RealBagRecordConfig, rng: np.random.Generator) -> np.ndarray:
    """Odometry poses [N, 3] (x, y, yaw of base_link in the odom frame, the first at the origin) integrated
    from the true planar poses ``truth`` [N, 3] with the drift and noise of ``cfg`` (module docstring)."""
    delta = body_delta(truth[:-1], truth[1:])
    travel = np.hypot(delta[:, 0], delta[:, 1])
    reported = delta.copy()
    reported[:, :2] *= 1.0 + cfg.odometry_scale_error
    reported[:, 2] += math.radians(cfg.odometry_yaw_drift_deg_per_m) * travel
    reported += rng.normal(size=delta.shape) * np.array([cfg.odometry_noise_xy, cfg.odometry_noise_xy,
                                                         math.radians(cfg.odometry_noise_yaw_deg)])
    out = np.zeros_like(truth, dtype=np.float64)
    for k, d in enumerate(reported):
        out[k + 1] = apply_delta(out[k], d)
    return out


def odometry_drift(odometry: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """How far odometry [N, 3] (odom frame) drifts from the true planar track [N, 3]: travel (m), the end's
    position (m) and heading (deg) error with both started at the true start, and the position error per
    metre travelled."""
    start = truth[0]
    c, s = math.cos(start[2]), math.sin(start[2])
    xy = start[:2] + odometry[:, :2] @ np.array([[c, s], [-s, c]])
    travel = float(np.linalg.norm(np.diff(truth[:, :2], axis=0), axis=1).sum())
    end_m = float(np.linalg.norm(xy[-1] - truth[-1, :2]))
    end_deg = float(abs(math.degrees(wrap_angle(start[2] + odometry[-1, 2] - truth[-1, 2]))))
    return {"travel_m": travel, "end_error_m": end_m, "end_error_deg": end_deg,
            "error_per_m": end_m / travel if travel > 0 else 0.0}


def _depth_camera(K: np.ndarray, size: tuple[int, int], scale: float) -> tuple[np.ndarray, tuple[int, int]]:
    """The depth camera ``scale`` times the size of the camera ``K`` / ``size`` (W, H), same optical centre."""
    w, h = max(1, round(size[0] * scale)), max(1, round(size[1] * scale))
    sx, sy = w / size[0], h / size[1]
    Kd = np.array([[K[0, 0] * sx, 0.0, (K[0, 2] + 0.5) * sx - 0.5],
                   [0.0, K[1, 1] * sy, (K[1, 2] + 0.5) * sy - 0.5], [0.0, 0.0, 1.0]])
    return Kd, (w, h)


def _valid_poses(reader: SceneReader, ids: list[int]) -> tuple[list[int], np.ndarray]:
    """The frames of ``ids`` with a valid pose, and their poses [N, 4, 4]."""
    poses = {i: reader.read_pose(i) for i in ids}
    kept = [i for i in ids if is_valid_pose(poses[i])]
    if not kept:
        raise DataError(f"{reader.path}: none of its {len(ids)} frames has a valid pose")
    return kept, np.stack([poses[i] for i in kept])


def _floor_frame(reader: SceneReader, cfg: Config) -> dict[str, Any]:
    """The scene's gravity and floor (``align_to_floor``, ``up: auto``) from ``resize.gravity_frames`` of its depth
    maps spread over the whole scene: the ground the robot's wheels roll on, known however few frames it records."""
    ids, poses = _valid_poses(reader, list(reader.frame_ids))
    sel = np.unique(np.linspace(0, len(ids) - 1, min(cfg.resize.gravity_frames, len(ids))).round().astype(int))
    depth = np.stack([reader.read_depth(ids[k]) for k in sel]).astype(np.float64) / reader.intrinsics.depth_shift
    depth_mm = np.rint(np.clip(depth, 0, 65.535) * 1000).astype(np.uint16)
    return align_to_floor(depth_mm, poses[sel], np.asarray(reader.intrinsics.K_depth), "auto", cfg.resize,
                          reader.name)


def record_scene_bag(cfg: Config, scene: Path | str, out: Path | str) -> dict[str, Any]:
    """Write the ScanNet-layout scene folder ``scene`` as a robot's bag ``out`` with ``cfg.real_bag.record``'s
    settings (module docstring); frames without a valid pose are left out.  Returns a summary: frames, left out,
    the odometry's drift, bag bytes, seconds."""
    t0 = time.perf_counter()
    rc = cfg.real_bag.record
    scene = Path(scene)
    reader = open_scene(scene.parent, scene.name)
    recorded = list(reader.frame_ids[:rc.max_frames] if rc.max_frames else reader.frame_ids)
    ids, poses = _valid_poses(reader, recorded)
    floor = _floor_frame(reader, cfg)
    aligned = np.asarray(floor.pop("T_align"))[None] @ poses
    truth = planar_pose(aligned)
    odometry = wheel_odometry(truth, rc, np.random.default_rng(cfg.data_seed))
    tilts = [camera_tilt(T) for T in aligned]
    mount = camera_pose(np.zeros(3), CameraTilt(*(float(np.median([getattr(t, a) for t in tilts]))
                                                  for a in ("height", "pitch", "roll"))))
    intr = reader.intrinsics
    if not np.allclose(intr.T_color_depth, np.eye(4), atol=1e-6):
        raise DataError(f"{reader.path}: colour and depth cameras are apart (extrinsics not identity); the bag "
                        f"carries no extrinsics, so depth must be registered to colour")
    K = np.asarray(intr.K_color, np.float64)
    K_depth, depth_size = _depth_camera(np.asarray(intr.K_depth, np.float64), tuple(intr.depth_size), rc.depth_scale)
    if not cfg.real_bag.topics.depth_camera_info_topic:  # no depth CameraInfo: depth must be colour's camera
        if depth_size != tuple(intr.color_size) or not np.allclose(K_depth, K):
            raise DataError(f"{reader.path}: depth {depth_size[0]}x{depth_size[1]} is not registered to colour at "
                            f"its size, so the bag needs real_bag.topics.depth_camera_info_topic")
        K_depth = None

    def frames() -> Iterator[BagFrame]:
        for k, i in enumerate(tqdm(ids, desc=f"record {reader.name}", unit="frame", leave=False)):
            depth = reader.read_depth(i).astype(np.float32) / np.float32(intr.depth_shift)
            if depth_size != tuple(intr.depth_size):
                depth = cv2.resize(depth, depth_size, interpolation=cv2.INTER_NEAREST)
            yield BagFrame(START_STAMP_NS + round(k * 1e9 / rc.rate_hz), reader.read_color(i), depth, K,
                           odometry[k], poses[k], K_depth)

    info = write_jackal_bag(out, frames(), cfg.real_bag.topics, T_base_camera=mount, rgb_encoding=rc.colour,
                            depth_encoding=rc.depth_encoding, jpeg_quality=rc.jpeg_quality)
    return {"scene": reader.name, "frames": info["frames"], "left_out": len(recorded) - len(ids),
            "colour": rc.colour, "depth_encoding": rc.depth_encoding, "depth_size": list(depth_size),
            "colour_size": list(intr.color_size), "gravity": floor, "odometry": odometry_drift(odometry, truth),
            "bag_bytes": info["bytes"], "seconds": round(time.perf_counter() - t0, 2)}
