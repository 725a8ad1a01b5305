"""Rays of planar poses for the rendering baselines: many poses x a few pixels in one batch.

A pose is (x, y, alpha) plus the known tilt (``rnr.localization.pose``); the camera-frame directions of
the chosen pixels are computed once and rotated by every pose, so rendering P poses x B pixels is one
``MapRenderer.render_rays`` call of P * B rays.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from rnr.localization.pose import CameraTilt, pose_matrix_torch


def pixel_directions(K: Tensor, pixels: Tensor, W: int) -> tuple[Tensor, Tensor]:
    """Unit camera-frame directions [B, 3] of flat pixel indices ``pixels`` [B] (row * W + col) and their
    ``z_scale`` [B] (camera z-depth = z_scale * distance), for intrinsics ``K`` [3, 3]; dtype of ``K``."""
    col = (pixels % W).to(K.dtype)
    row = torch.div(pixels, W, rounding_mode="floor").to(K.dtype)
    pix = torch.stack([col, row, torch.ones_like(col)], dim=-1)
    cam = torch.linalg.solve(K, pix.T).T
    norm = cam.norm(dim=-1)
    return cam / norm[:, None], 1.0 / norm


def pose_rays(xya: Tensor, tilt: CameraTilt, dirs_cam: Tensor) -> tuple[Tensor, Tensor]:
    """World rays of poses ``xya`` [P, 3] through camera directions ``dirs_cam`` [B, 3] ->
    (origins [P * B, 3], dirs [P * B, 3]), pose-major; differentiable w.r.t. ``xya``."""
    T = pose_matrix_torch(xya, tilt)  # [P, 4, 4]
    dirs = torch.einsum("pij,bj->pbi", T[:, :3, :3], dirs_cam.to(xya.dtype))
    origins = T[:, None, :3, 3].expand_as(dirs)
    return origins.reshape(-1, 3), dirs.reshape(-1, 3)


def downsample_image(rgb: np.ndarray, K: np.ndarray, factor: int) -> tuple[Tensor, Tensor]:
    """Average-pool ``rgb`` [H, W, 3] uint8 by ``factor`` -> (colour [H // f, W // f, 3] float32 in [0, 1],
    matching intrinsics [3, 3] float64: pixel (i, j) of the result is the centre of its f x f block)."""
    if factor < 1:
        raise ValueError(f"downsample factor must be >= 1, got {factor}")
    img = torch.as_tensor(np.asarray(rgb)).to(torch.float32) / 255.0
    H, W = img.shape[0] // factor, img.shape[1] // factor
    if H < 1 or W < 1:
        raise ValueError(f"image {tuple(img.shape[:2])} is smaller than the down-sampling factor {factor}")
    img = img[:H * factor, :W * factor].reshape(H, factor, W, factor, 3).mean(dim=(1, 3))
    Kd = torch.as_tensor(np.asarray(K, dtype=np.float64)).clone()
    Kd[0, 0] /= factor
    Kd[1, 1] /= factor
    Kd[0, 2] = (Kd[0, 2] - (factor - 1) / 2) / factor
    Kd[1, 2] = (Kd[1, 2] - (factor - 1) / 2) / factor
    return img, Kd
