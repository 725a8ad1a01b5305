"""ScanNet's export layout (what ``SensReader/python/reader.py`` writes), and a writer for it.

A scene folder holds::

    color/<i>.jpg                      RGB JPEG, any size (ScanNet: 1296x968)
    depth/<i>.png                      uint16 PNG, depth * depth_shift (ScanNet: mm, 640x480), 0 = invalid
    pose/<i>.txt                       4x4 camera-to-world (OpenCV camera axes), '-inf' rows when invalid
    intrinsic/intrinsic_color.txt      4x4, K in the top-left 3x3
    intrinsic/intrinsic_depth.txt
    intrinsic/extrinsic_color.txt      4x4 colour-camera-to-device
    intrinsic/extrinsic_depth.txt      4x4 depth-camera-to-device

``i`` counts from 0 without zero padding.  The synthetic generator writes this layout so that
its scenes go through the very reader real ScanNet data goes through.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from rnr.io.atomic import atomic_write_bytes, atomic_write_text


@dataclass
class SceneIntrinsics:
    """Camera model of one scene.

    ``K_color``/``K_depth`` are 3x3 pixel intrinsics; ``color_size``/``depth_size`` are (W, H);
    ``extrinsic_color``/``extrinsic_depth`` are 4x4 camera-to-device; depth in metres is
    ``raw / depth_shift``.
    """

    K_color: np.ndarray
    K_depth: np.ndarray
    color_size: tuple[int, int]
    depth_size: tuple[int, int]
    extrinsic_color: np.ndarray
    extrinsic_depth: np.ndarray
    depth_shift: float = 1000.0

    @property
    def T_color_depth(self) -> np.ndarray:
        """4x4 transform of depth-camera points into the colour camera."""
        return np.linalg.inv(self.extrinsic_color) @ self.extrinsic_depth

    def view_overlap(self, distance_m: float = 2.0, step: int = 4) -> tuple[float, float]:
        """(share of the depth image the colour camera sees, share of the colour image the depth camera
        sees), for a wall ``distance_m`` in front of the cameras (pixels sampled every ``step``).
        Registered cameras share most of their views (ScanNet's, the fixtures': about 1.0, 1.0); a
        wrong focal length or principal point shrinks one share or the other."""
        T = self.T_color_depth
        return (_share_seen(self.K_depth, self.depth_size, T, self.K_color, self.color_size, distance_m, step),
                _share_seen(self.K_color, self.color_size, np.linalg.inv(T), self.K_depth, self.depth_size,
                            distance_m, step))


def _share_seen(K_a: np.ndarray, size_a: tuple[int, int], T_ba: np.ndarray, K_b: np.ndarray,
                size_b: tuple[int, int], distance_m: float, step: int) -> float:
    """Share of camera a's pixels whose point ``distance_m`` away lands inside camera b's image."""
    K_a, K_b = np.asarray(K_a, np.float64), np.asarray(K_b, np.float64)
    u, v = np.meshgrid(np.arange(0, size_a[0], step, dtype=np.float64), np.arange(0, size_a[1], step, dtype=np.float64))
    points = np.stack([(u - K_a[0, 2]) / K_a[0, 0], (v - K_a[1, 2]) / K_a[1, 1], np.ones_like(u)], -1) * distance_m
    points = points.reshape(-1, 3) @ np.asarray(T_ba)[:3, :3].T + np.asarray(T_ba)[:3, 3]
    z = points[:, 2]
    ahead = z > 1e-6
    zs = np.where(ahead, z, 1.0)
    ub, vb = K_b[0, 0] * points[:, 0] / zs + K_b[0, 2], K_b[1, 1] * points[:, 1] / zs + K_b[1, 2]
    inside = ahead & (ub >= -0.5) & (ub <= size_b[0] - 0.5) & (vb >= -0.5) & (vb <= size_b[1] - 0.5)
    return float(np.mean(inside))


def format_matrix(m: np.ndarray) -> str:
    """A 4x4 matrix as ScanNet writes it: 4 lines of 4 '%f' numbers."""
    return "".join(" ".join(f"{float(v):f}" for v in row) + "\n" for row in np.asarray(m, dtype=np.float64))


def intrinsic_4x4(K: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = K
    return out


class ExportWriter:
    """Writes one scene folder in the export layout, one frame at a time (each file atomically)."""

    def __init__(self, path: Path | str, intrinsics: SceneIntrinsics, jpeg_quality: int = 90):
        self.path = Path(path)
        self.jpeg_quality = int(jpeg_quality)
        for sub in ("color", "depth", "pose", "intrinsic"):
            (self.path / sub).mkdir(parents=True, exist_ok=True)
        d = self.path / "intrinsic"
        atomic_write_text(d / "intrinsic_color.txt", format_matrix(intrinsic_4x4(intrinsics.K_color)))
        atomic_write_text(d / "intrinsic_depth.txt", format_matrix(intrinsic_4x4(intrinsics.K_depth)))
        atomic_write_text(d / "extrinsic_color.txt", format_matrix(intrinsics.extrinsic_color))
        atomic_write_text(d / "extrinsic_depth.txt", format_matrix(intrinsics.extrinsic_depth))
        self.depth_shift = intrinsics.depth_shift

    def write_frame(self, index: int, color_rgb: np.ndarray, depth_raw: np.ndarray, pose: np.ndarray) -> None:
        """``color_rgb`` uint8 [H, W, 3]; ``depth_raw`` uint16 [H, W] (metres * depth_shift); ``pose`` 4x4."""
        if color_rgb.dtype != np.uint8 or color_rgb.ndim != 3:
            raise ValueError(f"frame {index}: colour must be uint8 [H, W, 3], got {color_rgb.dtype} {color_rgb.shape}")
        if depth_raw.dtype != np.uint16 or depth_raw.ndim != 2:
            raise ValueError(f"frame {index}: depth must be uint16 [H, W], got {depth_raw.dtype} {depth_raw.shape}")
        ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(color_rgb, cv2.COLOR_RGB2BGR),
                               [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        ok2, png = cv2.imencode(".png", depth_raw)
        if not (ok and ok2):
            raise RuntimeError(f"frame {index}: image encoding failed")
        # renamed into place (never half-written) but not fsynced: a data set is rewritten whole
        atomic_write_bytes(self.path / "color" / f"{index}.jpg", jpg.tobytes(), durable=False)
        atomic_write_bytes(self.path / "depth" / f"{index}.png", png.tobytes(), durable=False)
        atomic_write_bytes(self.path / "pose" / f"{index}.txt", format_matrix(pose).encode(), durable=False)
