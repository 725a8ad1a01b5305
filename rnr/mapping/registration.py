"""Registration F_reg (eqs. 2-4, 6-7): back-project each pixel, find its cell (eq. 1), scatter beta*c and beta.

A frame's local map is kept as running sums ``S = sum beta c`` [D, U, V] and ``N = sum beta`` [U, V]
rather than as the mean M^l = S / N, so that fusing frames (``fusion.GlobalMap``) is an exact sum.
Registered pixels are those with finite depth in (0, max_depth_m], a finite world point whose height
lies in [height_min, height_max] and whose cell lies inside the map; everything else is dropped
(never clamped onto the border).  Cell indices and the filters are computed in float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from rnr.config import MapConfig
from rnr.mapping.encoder import MapEncoder
from rnr.mapping.positional import pixel_position_encoding
from rnr.mapping.weights import pixel_weights


@dataclass(frozen=True)
class MapGrid:
    """The map's grid: origin corner ``origin_xy`` = (x0, y0) metres, ``size`` U = V cells of ``cell_size`` s."""

    origin_xy: tuple[float, float]
    size: int
    cell_size: float

    def cells(self, points_xy: Tensor) -> tuple[Tensor, Tensor]:
        """Eq. 1: ``points_xy`` [..., 2] -> (u, v) int64 [...] = floor((x - x0)/s), floor((y - y0)/s).

        Computed in float64 (like ``rnr.geometry.point_to_cell``); indices may fall outside [0, U).
        """
        origin = torch.tensor(self.origin_xy, dtype=torch.float64, device=points_xy.device)
        uv = torch.floor((points_xy.detach().to(torch.float64) - origin) / self.cell_size).to(torch.int64)
        return uv[..., 0], uv[..., 1]

    def contains(self, u: Tensor, v: Tensor) -> Tensor:
        """Bool [...]: the cells (u, v) lie inside the U x V map."""
        return (u >= 0) & (u < self.size) & (v >= 0) & (v < self.size)


def grid_for_scene(points_or_poses: Tensor | np.ndarray, cfg: MapConfig) -> MapGrid:
    """A grid centred on a scene: ``points_or_poses`` [N, 4, 4] camera-to-world poses (their
    positions are used; non-finite poses are skipped) or points [..., 2 or 3].

    The centre of the x-y bounding box goes to the map centre; the origin is snapped to a multiple
    of s, so in-cell positions (and the positional encoding) agree between maps of one world.
    """
    data = torch.as_tensor(points_or_poses, dtype=torch.float64)
    xy = data[:, :2, 3] if data.ndim == 3 and data.shape[-2:] == (4, 4) else data.reshape(-1, data.shape[-1])[:, :2]
    xy = xy[torch.isfinite(xy).all(dim=1)]
    if len(xy) == 0:
        raise ValueError("grid_for_scene: no finite position to centre the map on")
    centre = (xy.min(dim=0).values + xy.max(dim=0).values) / 2
    half = cfg.size * cfg.cell_size / 2
    x0, y0 = (round((float(c) - half) / cfg.cell_size) * cfg.cell_size for c in centre)
    return MapGrid(origin_xy=(x0, y0), size=cfg.size, cell_size=cfg.cell_size)


def backproject_frames(depth: Tensor, K: Tensor, T_wc: Tensor) -> Tensor:
    """World points of depth maps: ``depth`` [B, H, W] metres, ``K`` [3, 3] or [B, 3, 3],
    ``T_wc`` [B, 4, 4] camera-to-world -> [B, H, W, 3] (dtype of ``depth``).

    ``p = T_wc (z K^-1 [u, v, 1])`` with pixel centres at integer (u = column, v = row); depth 0
    gives the camera centre (``registration_mask`` drops those pixels).
    """
    b, h, w = depth.shape
    K = torch.as_tensor(K, dtype=depth.dtype, device=depth.device).expand(b, 3, 3)
    T_wc = torch.as_tensor(T_wc, dtype=depth.dtype, device=depth.device)
    v, u = torch.meshgrid(torch.arange(h, dtype=depth.dtype, device=depth.device),
                          torch.arange(w, dtype=depth.dtype, device=depth.device), indexing="ij")
    pix = torch.stack((u, v, torch.ones_like(u)), dim=-1).reshape(1, h * w, 3)  # [1, HW, 3]
    rays = pix @ torch.linalg.inv(K).transpose(1, 2)  # [B, HW, 3], z = 1
    cam = rays * depth.reshape(b, h * w, 1)
    world = cam @ T_wc[:, :3, :3].transpose(1, 2) + T_wc[:, None, :3, 3]
    return world.reshape(b, h, w, 3)


def registration_mask(points_world: Tensor, depth: Tensor, grid: MapGrid, cfg: MapConfig) -> Tensor:
    """Bool [B, H, W]: the pixels that ``register`` scatters (see the module docstring).

    ``points_world`` [B, H, W, 3], ``depth`` [B, H, W] metres.  Raises ValueError if a pixel with
    valid depth has a non-finite world point (a non-finite pose or intrinsics).
    The number of registered pixels per frame is ``registration_mask(...).sum(dim=(1, 2))``.
    """
    return registration_cells(points_world, depth, grid, cfg)[0]


def registration_cells(points_world: Tensor, depth: Tensor, grid: MapGrid,
                       cfg: MapConfig) -> tuple[Tensor, Tensor, Tensor]:
    """(:func:`registration_mask`, u, v): the mask and every pixel's cell (int64 [B, H, W], eq. 1; only
    meaningful where the mask is set), computed once for F_reg's mask, weights and scatter."""
    d = depth.detach().to(torch.float64)
    depth_ok = torch.isfinite(d) & (d > 0) & (d <= cfg.max_depth_m)
    pts = points_world.detach().to(torch.float64)
    bad = depth_ok & ~torch.isfinite(pts).all(dim=-1)
    if bad.any():
        frames = sorted({int(i) for i in bad.nonzero()[:, 0]})
        raise ValueError(f"points_world is not finite at {int(bad.sum())} pixels with valid depth in frames "
                         f"{frames}: check the poses T_wc and intrinsics K")
    z = pts[..., 2]
    u, v = grid.cells(pts[..., :2])
    return depth_ok & (z >= cfg.height_min) & (z <= cfg.height_max) & grid.contains(u, v), u, v


def _check_finite(name: str, values: Tensor) -> None:
    # a finite sum means every value is finite (inf and NaN propagate through addition); only a
    # non-finite sum (or an overflowing one) needs the element-wise test
    values = values.detach()
    if values.numel() and not torch.isfinite(values.sum()) and not torch.isfinite(values).all():
        raise ValueError(f"{name} is not finite at a pixel being registered")


def register(latents: Tensor, beta: Tensor, points_world: Tensor, depth: Tensor, grid: MapGrid,
             cfg: MapConfig, cells: tuple[Tensor, Tensor, Tensor] | None = None) -> tuple[Tensor, Tensor]:
    """F_reg's scatter (eqs. 6-7 as sums): ``latents`` C_t [B, D, H, W], ``beta`` [B, H, W],
    ``points_world`` [B, H, W, 3], ``depth`` [B, H, W] metres ->
    (S [B, D, U, V] = sum beta c, N [B, U, V] = sum beta) per frame.

    Differentiable w.r.t. ``latents`` and ``beta``.  A frame with nothing to register gives zeros.
    Raises ValueError naming ``latents`` or ``beta`` if one is non-finite at a registered pixel.
    ``cells``: :func:`registration_cells` of these points when the caller has it already.
    """
    b, d, h, w = latents.shape
    if beta.shape != (b, h, w) or depth.shape != (b, h, w) or points_world.shape != (b, h, w, 3):
        raise ValueError(f"register: latents {tuple(latents.shape)}, beta {tuple(beta.shape)}, depth "
                         f"{tuple(depth.shape)}, points_world {tuple(points_world.shape)} do not agree")
    mask, u, v = cells if cells is not None else registration_cells(points_world, depth, grid, cfg)
    frame = torch.arange(b, device=latents.device).view(b, 1, 1).expand(b, h, w)
    pixels = mask.flatten().nonzero().squeeze(1)  # [P] registered pixels of the flattened [B, H, W]
    cell = ((frame * grid.size + u) * grid.size + v).flatten()[pixels]  # [P] flat index into [B, U, V]
    # channels-first gather and scatter ([D, P] into [D, B U V]): no [B, H, W, D] or [B U V, D] copies
    c = latents.transpose(0, 1).reshape(d, b * h * w).index_select(1, pixels)  # [D, P]
    weight = beta.flatten()[pixels]  # [P]
    _check_finite("latents", c)
    _check_finite("beta", weight)
    n_cells = b * grid.size * grid.size
    S = latents.new_zeros(d, n_cells).index_add(1, cell, c * weight)
    N = beta.new_zeros(n_cells).index_add(0, cell, weight)
    S = S.view(d, b, grid.size, grid.size).transpose(0, 1).contiguous()
    return S, N.view(b, grid.size, grid.size)


def register_reference(latents: Tensor, beta: Tensor, points_world: Tensor, depth: Tensor, grid: MapGrid,
                       cfg: MapConfig) -> tuple[Tensor, Tensor]:
    """``register`` written as a plain loop over pixels (slow; the reference the tests hold it to)."""
    b, d, h, w = latents.shape
    S = torch.zeros(b, d, grid.size, grid.size, dtype=latents.dtype)
    N = torch.zeros(b, grid.size, grid.size, dtype=beta.dtype)
    x0, y0 = grid.origin_xy
    for i in range(b):
        for r in range(h):
            for col in range(w):
                z_cam = float(depth[i, r, col])
                if not (math.isfinite(z_cam) and 0 < z_cam <= cfg.max_depth_m):
                    continue
                x, y, z = (float(t) for t in points_world[i, r, col])
                if not (cfg.height_min <= z <= cfg.height_max):
                    continue
                u, v = math.floor((x - x0) / grid.cell_size), math.floor((y - y0) / grid.cell_size)
                if not (0 <= u < grid.size and 0 <= v < grid.size):
                    continue
                S[i, :, u, v] += beta[i, r, col] * latents[i, :, r, col]
                N[i, u, v] += beta[i, r, col]
    return S, N


@dataclass
class LocalMaps:
    """Per-frame output of F_reg: S [B, D, U, V], N [B, U, V] and ``count`` [B] registered pixels;
    ``logits`` [B, H, W] (None without ``weight``) and ``mask`` [B, H, W] bool (the registered
    pixels) for diagnostics such as :func:`rnr.mapping.weights.logit_spread`; ``latents`` [B, D, H, W]
    (C_t), ``heights`` [B, H, W] (each pixel's floor-relative height, metres) and ``cells`` [B, H, W]
    int64 (its flat cell index u V + v, meaningful where ``mask`` is set) for
    :func:`rnr.mapping.height_share.height_r2`."""

    S: Tensor
    N: Tensor
    count: Tensor
    logits: Tensor | None = None
    mask: Tensor | None = None
    latents: Tensor | None = None
    heights: Tensor | None = None
    cells: Tensor | None = None


def register_frames(encoder: MapEncoder, rgb: Tensor, depth: Tensor, K: Tensor, T_wc: Tensor, grid: MapGrid,
                    cfg: MapConfig) -> LocalMaps:
    """F_reg(I_t (+ gamma(q)), p_t; theta_enc) of a batch of frames (eqs. 4 and 7).

    ``rgb`` [B, 3, H, W] in [0, 1], ``depth`` [B, H, W] metres, ``K`` [3, 3] or [B, 3, 3], ``T_wc``
    [B, 4, 4].  Back-projects, encodes (with the positional encoding if ``encoder.pe``), takes
    beta over the registered pixels (softmax of the logits if ``encoder.weight``, else counts) and
    scatters.  Raises ValueError naming ``T_wc`` if a frame with valid depth has a non-finite pose.
    """
    d = depth.detach()
    has_depth = (torch.isfinite(d) & (d > 0) & (d <= cfg.max_depth_m)).flatten(1).any(dim=1)
    bad_pose = has_depth & ~torch.isfinite(torch.as_tensor(T_wc)).flatten(1).all(dim=1)
    if bad_pose.any():
        raise ValueError(f"T_wc is not finite for frames {bad_pose.nonzero()[:, 0].tolist()} that have valid depth")
    points = backproject_frames(depth, K, T_wc)
    cells = registration_cells(points, depth, grid, cfg)
    mask = cells[0]
    position = (pixel_position_encoding(points, grid.origin_xy, grid.cell_size, encoder.pe_bands, mask)
                if encoder.pe else None)
    latents, logits = encoder(rgb, depth.unsqueeze(1), position)
    S, N = register(latents, pixel_weights(logits, mask), points, depth, grid, cfg, cells)
    return LocalMaps(S=S, N=N, count=mask.sum(dim=(1, 2)), logits=logits, mask=mask, latents=latents,
                     heights=points[..., 2], cells=cells[1] * grid.size + cells[2])
