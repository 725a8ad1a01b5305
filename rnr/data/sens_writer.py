"""Writes ScanNet SensorData (``.sens``, version 4) files: JPEG colour, zlib depth.

Layout (little-endian, packed)::

    uint32 version = 4; uint64 n; char[n] sensor_name
    float32[16] intrinsic_color, extrinsic_color, intrinsic_depth, extrinsic_depth (row-major 4x4)
    int32 color_compression (2 = jpeg); int32 depth_compression (1 = zlib_ushort)
    uint32 color_width, color_height, depth_width, depth_height; float32 depth_shift
    uint64 num_frames; per frame: float32[16] camera_to_world; uint64 timestamp_color, timestamp_depth;
        uint64 color_size_bytes, depth_size_bytes; colour bytes; depth bytes
    uint64 num_imu_frames (= 0 here)
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np

from rnr.data.scannet_layout import SceneIntrinsics, intrinsic_4x4
from rnr.io.atomic import atomic_open

SENS_VERSION = 4
COLOR_JPEG = 2
DEPTH_ZLIB_USHORT = 1


def _mat_bytes(m: np.ndarray) -> bytes:
    return np.asarray(m, dtype="<f4").reshape(16).tobytes()


def _header_bytes(intrinsics: SceneIntrinsics, sensor_name: str) -> bytes:
    name = sensor_name.encode("utf-8")
    return b"".join([
        struct.pack("<IQ", SENS_VERSION, len(name)), name,
        _mat_bytes(intrinsic_4x4(intrinsics.K_color)), _mat_bytes(intrinsics.extrinsic_color),
        _mat_bytes(intrinsic_4x4(intrinsics.K_depth)), _mat_bytes(intrinsics.extrinsic_depth),
        struct.pack("<ii", COLOR_JPEG, DEPTH_ZLIB_USHORT),
        struct.pack("<IIII", *intrinsics.color_size, *intrinsics.depth_size),
        struct.pack("<f", intrinsics.depth_shift),
    ])


def _frame_bytes(index: int, intrinsics: SceneIntrinsics, color_rgb: np.ndarray, depth_raw: np.ndarray,
                 pose: np.ndarray, timestamp: int, jpeg_quality: int) -> bytes:
    wc, hc = intrinsics.color_size
    wd, hd = intrinsics.depth_size
    if color_rgb.dtype != np.uint8 or color_rgb.shape != (hc, wc, 3):
        raise ValueError(f"frame {index}: colour must be uint8 [{hc}, {wc}, 3], "
                         f"got {color_rgb.dtype} {color_rgb.shape}")
    if depth_raw.dtype != np.uint16 or depth_raw.shape != (hd, wd):
        raise ValueError(f"frame {index}: depth must be uint16 [{hd}, {wd}], got {depth_raw.dtype} {depth_raw.shape}")
    ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(color_rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
    if not ok:
        raise RuntimeError(f"frame {index}: JPEG encoding failed")
    depth_z = zlib.compress(np.ascontiguousarray(depth_raw, dtype="<u2").tobytes())
    return b"".join([
        _mat_bytes(pose), struct.pack("<QQQQ", timestamp, timestamp, jpg.size, len(depth_z)), jpg.tobytes(), depth_z,
    ])


def write_sens(path: Path | str, intrinsics: SceneIntrinsics,
               frames: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray, int]],
               sensor_name: str = "rnr.write_sens", jpeg_quality: int = 90) -> None:
    """Write a SensorData v4 file atomically.

    ``frames`` yields (``color_rgb`` uint8 [Hc, Wc, 3], ``depth_raw`` uint16 [Hd, Wd], ``pose`` 4x4
    camera-to-world, ``timestamp`` int, used for colour and depth), sizes as in ``intrinsics``.
    """
    with atomic_open(path, "wb") as fh:
        fh.write(_header_bytes(intrinsics, sensor_name))
        count_at = fh.tell()
        fh.write(struct.pack("<Q", 0))
        n = 0
        for n, (color, depth, pose, timestamp) in enumerate(frames, start=1):
            fh.write(_frame_bytes(n - 1, intrinsics, color, depth, pose, int(timestamp), jpeg_quality))
        fh.write(struct.pack("<Q", 0))
        fh.seek(count_at)
        fh.write(struct.pack("<Q", n))
