"""Camera rays of a pinhole camera in the world frame.

Conventions (as ``rnr.geometry``): OpenCV camera axes (x right, y down, z forward), camera-to-world
pose ``T_wc``, pixel centres at integer coordinates, flat pixel index ``row * W + col``.
"""

from __future__ import annotations

import torch


def camera_rays(K: torch.Tensor, T_wc: torch.Tensor, H: int, W: int,
                pixels: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """World rays through pixel centres.

    ``K`` [3, 3], ``T_wc`` [4, 4], image size ``H`` x ``W``, ``pixels`` optional LongTensor [R] of flat
    indices (default: all ``H * W`` pixels, row-major) -> (``origins`` [R, 3], ``dirs`` [R, 3] unit
    vectors in the world, ``z_scale`` [R]) where ``z_scale * distance`` along a ray is the camera z-depth.
    Differentiable w.r.t. ``T_wc`` (and ``K``); the dtype is ``T_wc``'s if floating, else float32.
    """
    T_wc = torch.as_tensor(T_wc)
    dtype = T_wc.dtype if T_wc.is_floating_point() else torch.float32
    T_wc = T_wc.to(dtype)
    K = torch.as_tensor(K).to(device=T_wc.device, dtype=dtype)
    if pixels is None:
        pixels = torch.arange(H * W, device=T_wc.device)
    pixels = torch.as_tensor(pixels, device=T_wc.device)
    col = (pixels % W).to(dtype)
    row = torch.div(pixels, W, rounding_mode="floor").to(dtype)
    pix = torch.stack([col, row, torch.ones_like(col)], dim=-1)  # [R, 3]
    cam = torch.linalg.solve(K, pix.T).T  # K^-1 [u, v, 1]: z component 1
    norm = cam.norm(dim=-1)
    dirs = (cam / norm[:, None]) @ T_wc[:3, :3].T
    origins = T_wc[:3, 3].expand_as(dirs)
    return origins, dirs, 1.0 / norm


def surface_points(origins: torch.Tensor, dirs: torch.Tensor, z_scale: torch.Tensor,
                   depth: torch.Tensor) -> torch.Tensor:
    """Where rays meet the surface the sensor measured: ``origins``, ``dirs`` [R, 3] (unit), ``z_scale`` [R] (as
    :func:`camera_rays`), ``depth`` [R] camera z-depth in metres -> world points [R, 3] (the ray's origin where
    ``depth`` is 0). The distance along a ray is ``depth / z_scale``."""
    return origins + dirs * (depth / z_scale)[:, None]
