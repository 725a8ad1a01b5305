"""Camera geometry and the map's point-to-cell rule (eq. 1 of the paper).

Conventions: metres; camera axes OpenCV (x right, y down, z forward); poses are camera-to-world
4x4 ``T_wc``; pixel centres sit at integer coordinates (``u`` = column index, ``v`` = row index).
"""

from __future__ import annotations

import numpy as np


def backproject(depth_m: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Camera-frame points of a depth map.

    ``depth_m`` [H, W] metres (z along the optical axis; 0 gives the camera centre),
    ``K`` [3, 3] -> [H, W, 3] with ``p = z * K^-1 [u, v, 1]``.
    """
    depth_m = np.asarray(depth_m, dtype=np.float64)
    h, w = depth_m.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(K).T
    return rays * depth_m[..., None]


def transform_points(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply a 4x4 rigid transform ``T`` to points ``pts`` [..., 3] -> [..., 3]."""
    T = np.asarray(T, dtype=np.float64)
    return np.asarray(pts, dtype=np.float64) @ T[:3, :3].T + T[:3, 3]


def project(pts_cam: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates of camera-frame points.

    ``pts_cam`` [..., 3], ``K`` [3, 3] -> (``uv`` [..., 2], ``z`` [...]); ``uv`` is NaN where
    ``z <= 0`` (behind or at the camera).
    """
    pts_cam = np.asarray(pts_cam, dtype=np.float64)
    z = pts_cam[..., 2]
    hom = pts_cam @ np.asarray(K, dtype=np.float64).T
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = hom[..., :2] / hom[..., 2:3]
    uv[z <= 0] = np.nan
    return uv, z


def is_valid_pose(T: np.ndarray, tol: float = 1e-3) -> bool:
    """True if ``T`` is a finite 4x4 rigid transform: ``R R^T ~ I``, ``det R ~ +1``, last row [0, 0, 0, 1]."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        return False
    R = T[:3, :3]
    return bool(np.allclose(R @ R.T, np.eye(3), atol=tol)
                and abs(np.linalg.det(R) - 1.0) < tol
                and np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=tol))


def point_to_cell(xy: np.ndarray, origin: tuple[float, float], cell_size: float) -> np.ndarray:
    """Eq. 1: grid cell of ground-plane points.

    ``xy`` [..., 2] world (x, y) -> int64 [..., 2] ``(u, v) = (floor((x - x0)/s), floor((y - y0)/s))``
    for the map's origin corner ``origin = (x0, y0)`` and cell size ``s``.
    """
    rel = (np.asarray(xy, dtype=np.float64) - np.asarray(origin, dtype=np.float64)) / float(cell_size)
    return np.floor(rel).astype(np.int64)


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The minimal rotation [3, 3] taking direction ``a`` [3] to direction ``b`` [3].

    Rotates about ``a x b`` by the angle between them; for ``a == -b`` the axis is any one
    perpendicular to ``a`` (a half turn).
    """
    a = np.asarray(a, dtype=np.float64) / np.linalg.norm(a)
    b = np.asarray(b, dtype=np.float64) / np.linalg.norm(b)
    axis = np.cross(a, b)
    sin, cos = np.linalg.norm(axis), float(np.dot(a, b))
    if sin < 1e-12:
        if cos > 0:
            return np.eye(3)
        axis = np.cross(a, np.eye(3)[np.argmin(np.abs(a))])
        sin = 0.0
    axis = axis / np.linalg.norm(axis)
    angle = np.arctan2(sin, cos)
    Kx = _skew(axis)
    return np.eye(3) + np.sin(angle) * Kx + (1.0 - np.cos(angle)) * (Kx @ Kx)
