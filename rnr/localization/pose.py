"""Planar poses (x, y, alpha) and the known camera tilt: the 3-DoF state of localization.

Conventions (``../shared/DESIGN.md``): world z up, floor at z = 0; camera OpenCV axes; ``T_wc``
camera-to-world.  The yaw alpha is the heading of the optical axis on the ground plane, from +x
towards +y.  A camera pose decomposes exactly as (see ``rnr.data.synthetic.poses_from_angles``)

    R_wc = level(alpha) @ Rx(pitch) @ Rz(roll),   level(alpha) columns = (right, down, forward)

with ``right = (sin a, -cos a, 0)``, ``down = (0, 0, -1)``, ``forward = (cos a, sin a, 0)``, so
``pitch > 0`` tilts the optical axis up and ``roll`` turns the image about it.  The *body* frame of a
planar pose has x forward (along alpha) and y to the left; odometry deltas ``(dx, dy, dalpha)`` are
expressed in it.  Height, pitch and roll are the known part (:class:`CameraTilt`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor


@dataclass(frozen=True)
class CameraTilt:
    """The known part of a camera pose: height above the floor (m), pitch and roll (rad)."""

    height: float
    pitch: float = 0.0
    roll: float = 0.0


def wrap_angle(a):
    """Angles (numpy, torch or float) wrapped to [-pi, pi)."""
    if isinstance(a, Tensor):
        return torch.remainder(a + math.pi, 2 * math.pi) - math.pi
    return np.remainder(np.asarray(a, dtype=np.float64) + math.pi, 2 * math.pi) - math.pi


def angle_error_deg(a, b) -> np.ndarray:
    """Absolute orientation error in degrees, in [0, 180], of angles ``a`` and ``b`` (radians)."""
    return np.abs(np.degrees(wrap_angle(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64))))


def planar_pose(T_wc: np.ndarray) -> np.ndarray:
    """``T_wc`` [..., 4, 4] -> (x, y, alpha) [..., 3] (float64)."""
    T = np.asarray(T_wc, dtype=np.float64)
    forward = T[..., :3, 2]
    return np.stack([T[..., 0, 3], T[..., 1, 3], np.arctan2(forward[..., 1], forward[..., 0])], axis=-1)


def camera_tilt(T_wc: np.ndarray) -> CameraTilt:
    """The known part (height, pitch, roll) of one pose ``T_wc`` [4, 4]."""
    T = np.asarray(T_wc, dtype=np.float64)
    alpha = float(planar_pose(T)[2])
    ca, sa = math.cos(alpha), math.sin(alpha)
    level = np.array([[sa, 0.0, ca], [-ca, 0.0, sa], [0.0, -1.0, 0.0]])
    A = level.T @ T[:3, :3]  # = Rx(pitch) @ Rz(roll)
    roll = math.atan2(A[0, 1] * -1.0, A[0, 0])
    pitch = math.atan2(A[2, 1], A[1, 1])
    return CameraTilt(height=float(T[2, 3]), pitch=pitch, roll=roll)


def pose_matrix_torch(xya: Tensor, tilt: CameraTilt) -> Tensor:
    """Differentiable camera-to-world poses: ``xya`` [..., 3] (x, y, alpha) -> [..., 4, 4] (dtype of ``xya``)."""
    x, y, a = xya[..., 0], xya[..., 1], xya[..., 2]
    zero, one = torch.zeros_like(a), torch.ones_like(a)
    sa, ca = torch.sin(a), torch.cos(a)
    level = torch.stack([torch.stack([sa, zero, ca], -1), torch.stack([-ca, zero, sa], -1),
                         torch.stack([zero, -one, zero], -1)], -2)  # rows of the matrix
    cp, sp, cr, sr = (math.cos(tilt.pitch), math.sin(tilt.pitch), math.cos(tilt.roll), math.sin(tilt.roll))
    fixed = torch.tensor([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]], dtype=xya.dtype, device=xya.device) @ \
        torch.tensor([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]], dtype=xya.dtype, device=xya.device)
    R = level @ fixed
    t = torch.stack([x, y, torch.full_like(a, tilt.height)], -1)
    top = torch.cat([R, t.unsqueeze(-1)], -1)
    bottom = torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=xya.dtype, device=xya.device).expand(*top.shape[:-2], 1, 4)
    return torch.cat([top, bottom], -2)


def pose_matrix(xya, tilt: CameraTilt) -> np.ndarray:
    """``xya`` [..., 3] (x, y, alpha) and the known tilt -> ``T_wc`` [..., 4, 4] float64."""
    return pose_matrix_torch(torch.as_tensor(np.asarray(xya, dtype=np.float64)), tilt).numpy()


def body_delta(a, b) -> np.ndarray:
    """Odometry from planar pose ``a`` to ``b`` ([..., 3] each) in ``a``'s body frame: (dx, dy, dalpha)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[..., 2] - a[..., 2])], axis=-1)


def apply_delta(pose, delta):
    """Move planar poses ``pose`` [..., 3] by body-frame ``delta`` [..., 3] (numpy or torch, broadcast)."""
    if isinstance(pose, Tensor):
        c, s = torch.cos(pose[..., 2]), torch.sin(pose[..., 2])
        delta = torch.as_tensor(delta, dtype=pose.dtype, device=pose.device)
        return torch.stack([pose[..., 0] + c * delta[..., 0] - s * delta[..., 1],
                            pose[..., 1] + s * delta[..., 0] + c * delta[..., 1],
                            wrap_angle(pose[..., 2] + delta[..., 2])], -1)
    pose, delta = np.asarray(pose, dtype=np.float64), np.asarray(delta, dtype=np.float64)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    return np.stack([pose[..., 0] + c * delta[..., 0] - s * delta[..., 1],
                     pose[..., 1] + s * delta[..., 0] + c * delta[..., 1],
                     wrap_angle(pose[..., 2] + delta[..., 2])], axis=-1)
