"""Lookup of map latents at ground-plane points (bilinear, as GSN; or normalised, or nearest-cell).

A map is ``latents`` [D, U, V] with origin corner ``(x0, y0)`` and cell size ``s``: cell ``(u, v)``
covers ``[x0 + u s, x0 + (u+1) s) x [y0 + v s, y0 + (v+1) s)`` (eq. 1), so ``u`` runs along world x
and ``v`` along world y. Values are interpolated bilinearly between cell *centres*
``(x0 + (u + 0.5) s, y0 + (v + 0.5) s)``. Neighbours beyond the grid count as zero latents (the map
is padded with empty cells, like unobserved ones), and any point outside the map itself gets an
exact zero latent. Height is ignored. Differentiable w.r.t. the latents and the points.

:func:`lookup_latents_normalised` (``model.renderer.lookup: normalised``, a departure from GSN's plain
bilinear lookup) interpolates over the *observed* neighbours only and returns their interpolation
weight as one more channel: with the zero-padded lookup a point half a cell in front of a wall gets
half the wall's latent, so the field has to undo that scale before it can decode the wall's colour.
A cell counts as observed when any of its latent channels is non-zero (registration leaves
unobserved cells exactly 0).

:func:`lookup_latents_nearest` (``model.renderer.lookup: nearest``, also a departure from GSN) gives a
point the latent of the cell that contains it, no interpolation. RNR-Map++'s in-cell positional encoding
describes a pixel relative to *its* cell (eq. 5's gamma of the in-cell fraction), and the renderer's encoding
of a sample is relative to the cell that contains the sample (:meth:`rnr.rendering.field.RadianceField.encode`);
with bilinear interpolation the latent a sample gets is centred on a cell corner, not on that cell, so the field
has to undo a position-dependent mixture of four cells (docs/studies/recon-diagnostics.md, sections 2 and 4: on
oracle latents the nearest-cell lookup was the one change that helped, +0.77 dB). In the trained autoencoders it
lost in every design and variant (section 8), so it is off by default.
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


def lookup_latents_nearest(latents: torch.Tensor, origin_xy, cell_size: float, xy: torch.Tensor) -> torch.Tensor:
    """Latent of the cell that contains each point: ``latents`` [D, U, V], ``xy`` [N, 2] -> [N, D].

    Points outside the map get exact zeros. Differentiable w.r.t. the latents (not the points: the
    field's in-cell encoding carries the position inside a cell).
    """
    D, U, V = latents.shape
    g = torch.floor((xy - _origin(origin_xy, xy)) / cell_size).long()  # [N, 2] cell indices (u, v)
    inside = (g[:, 0] >= 0) & (g[:, 0] < U) & (g[:, 1] >= 0) & (g[:, 1] < V)
    flat = (g[:, 0].clamp(0, U - 1) * V + g[:, 1].clamp(0, V - 1))  # [N]
    out = latents.reshape(D, U * V).index_select(1, flat).t()  # [N, D]
    return out * inside[:, None].to(out.dtype)


def lookup_latents_nearest_reference(latents: torch.Tensor, origin_xy, cell_size: float,
                                     xy: torch.Tensor) -> torch.Tensor:
    """The plain per-point loop that :func:`lookup_latents_nearest` must equal (tests only)."""
    D, U, V = latents.shape
    x0, y0 = (float(o) for o in origin_xy)
    out = latents.new_zeros(xy.shape[0], D)
    for n, (x, y) in enumerate(xy.tolist()):
        u, v = math.floor((x - x0) / cell_size), math.floor((y - y0) / cell_size)
        if 0 <= u < U and 0 <= v < V:
            out[n] = latents[:, u, v]
    return out


MIN_MASS = 1e-3
"""Observed-neighbour weight below which :func:`lookup_latents_normalised` stops dividing (its latent -> 0)."""


def observed_cells(latents: torch.Tensor) -> torch.Tensor:
    """``latents`` [D, U, V] -> [1, U, V]: 1 where any channel is non-zero (an observed cell), else 0."""
    return (latents != 0).any(dim=0, keepdim=True).to(latents.dtype)


def lookup_latents_normalised(latents: torch.Tensor, origin_xy, cell_size: float, xy: torch.Tensor) -> torch.Tensor:
    """Bilinear lookup over observed cells: ``latents`` [D, U, V], ``xy`` [N, 2] -> [N, D + 1].

    With bilinear weights ``w_k`` of the four neighbours and ``o_k`` = 1 for observed ones, returns
    ``(sum_k w_k o_k l_k / m, m)`` where ``m = sum_k w_k o_k`` (the division stops below ``MIN_MASS``).
    One ``grid_sample`` call over the latents and the observed mask together.
    """
    D = latents.shape[0]
    both = lookup_latents(torch.cat([latents, observed_cells(latents)]), origin_xy, cell_size, xy)
    latent, mass = both[:, :D], both[:, D:]
    return torch.cat([latent / mass.clamp_min(MIN_MASS), mass], dim=-1)


def lookup_latents_normalised_reference(latents: torch.Tensor, origin_xy, cell_size: float,
                                        xy: torch.Tensor) -> torch.Tensor:
    """The per-point loop that :func:`lookup_latents_normalised` must equal (tests only)."""
    latent = lookup_latents_reference(latents, origin_xy, cell_size, xy)
    mass = lookup_latents_reference(observed_cells(latents), origin_xy, cell_size, xy)
    return torch.cat([latent / mass.clamp_min(MIN_MASS), mass], dim=-1)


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
