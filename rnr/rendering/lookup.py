"""Bilinear lookup of map latents at ground-plane points.

A map is ``latents`` [D, U, V] with origin corner ``(x0, y0)`` and cell size ``s``: cell ``(u, v)``
covers ``[x0 + u s, x0 + (u+1) s) x [y0 + v s, y0 + (v+1) s)`` (eq. 1), so ``u`` runs along world x
and ``v`` along world y. Values are interpolated bilinearly between cell *centres*
``(x0 + (u + 0.5) s, y0 + (v + 0.5) s)``. Neighbours beyond the grid count as zero latents (the map
is padded with empty cells, like unobserved ones), and any point outside the map itself gets an
exact zero latent. Height is ignored. Differentiable w.r.t. the latents and the points.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F


def _origin(origin_xy, like: torch.Tensor) -> torch.Tensor:
    return torch.as_tensor(origin_xy, dtype=like.dtype, device=like.device)


def lookup_latents_batched(latents: torch.Tensor, origin_xy, cell_size: float, xy: torch.Tensor) -> torch.Tensor:
    """Latents of ``B`` maps at their own points.

    ``latents`` [B, D, U, V], ``origin_xy`` [B, 2] (tensor or nested sequence), ``cell_size`` s,
    ``xy`` [B, N, 2] world points -> [B, N, D]. One ``grid_sample`` call (zero padding, cell-centred).
    """
    B, D, U, V = latents.shape
    g = (xy - _origin(origin_xy, xy)[:, None, :]) / cell_size  # [B, N, 2] continuous cell coordinates
    inside = (g[..., 0] >= 0) & (g[..., 0] < U) & (g[..., 1] >= 0) & (g[..., 1] < V)
    size = torch.tensor([U, V], dtype=g.dtype, device=g.device)
    # grid_sample's image is [H = U, W = V] and its grid holds (w, h) = (v, u) in [-1, 1], cell edges at +-1
    grid = (2.0 * g / size - 1.0).flip(-1)[:, :, None, :]
    out = F.grid_sample(latents, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    return out[..., 0].transpose(1, 2) * inside[..., None].to(out.dtype)


def lookup_latents(latents: torch.Tensor, origin_xy, cell_size: float, xy: torch.Tensor) -> torch.Tensor:
    """Latents of one map at world points: ``latents`` [D, U, V], ``origin_xy`` (x0, y0), ``xy`` [N, 2] -> [N, D]."""
    origin = _origin(origin_xy, xy)[None]
    return lookup_latents_batched(latents[None], origin, cell_size, xy[None])[0]


def lookup_latents_reference(latents: torch.Tensor, origin_xy, cell_size: float, xy: torch.Tensor) -> torch.Tensor:
    """The plain per-point loop that :func:`lookup_latents` must equal (same shapes; slow, tests only)."""
    D, U, V = latents.shape
    x0, y0 = (float(o) for o in origin_xy)
    out = latents.new_zeros(xy.shape[0], D)
    for n, (x, y) in enumerate(xy.tolist()):
        gu, gv = (x - x0) / cell_size, (y - y0) / cell_size
        if not (0 <= gu < U and 0 <= gv < V):
            continue
        u0, v0 = math.floor(gu - 0.5), math.floor(gv - 0.5)
        fu, fv = gu - 0.5 - u0, gv - 0.5 - v0
        for u, wu in ((u0, 1.0 - fu), (u0 + 1, fu)):
            for v, wv in ((v0, 1.0 - fv), (v0 + 1, fv)):
                if 0 <= u < U and 0 <= v < V:
                    out[n] += wu * wv * latents[:, u, v]
    return out
