"""How much of the encoder's latents the pixels' heights alone explain.

A PE encoder is given each pixel's floor-relative height (gamma(q), :mod:`rnr.mapping.positional`) and
can write it into the pixel's latent.  The renderer is given the height of every sample anyway, so a
latent component that is a function of height alone carries no appearance; after the projection it
only says which heights a cell was seen at.  :func:`height_r2` is the share of the latents' variance
that a least-squares fit on the height's encoding gamma(z / HEIGHT_SCALE_M) (the encoder's height
channels, plus a constant) explains, over the registered pixels of a batch of frames:

    R^2 = tr(C_lz C_zz^-1 C_zl) / tr(C_ll)

with C the (co)variances of the centred latents l [N, D] and height features z [N, 2 L]; with
``cells`` the same within map cells (each centred on its cell's mean).  It is differentiable in the
latents, so ``train_autoencoder.height_decorrelation`` can penalise the within-cell share, and both
are logged for every variant (``height_r2``, ``height_r2_cell`` in the training history).
"""

from __future__ import annotations

import torch
from torch import Tensor

from rnr.mapping.positional import HEIGHT_SCALE_M, gamma


def height_features(heights_m: Tensor, bands: int) -> Tensor:
    """gamma of floor-relative heights: ``heights_m`` [N] metres -> [N, 2 ``bands``] (the encoder's
    height channels, in gamma's order)."""
    return gamma((heights_m / HEIGHT_SCALE_M).unsqueeze(-1), bands)


def height_r2(latents: Tensor, heights_m: Tensor, mask: Tensor, bands: int, cells: Tensor | None = None,
              rtol: float = 1e-12) -> Tensor:
    """Share of the latents' variance explained by a linear fit on the height features.

    ``latents`` [B, D, H, W], ``heights_m`` [B, H, W] floor-relative heights in metres (any value at
    unregistered pixels), ``mask`` [B, H, W] bool (the registered pixels), ``bands`` of the height
    encoding -> scalar in [0, 1] (float64; 0 with fewer registered pixels than features + 2).
    ``cells`` [B, H, W] int64 (each pixel's map cell, any id per cell): the share *within* cells, i.e.
    both latents and features centred on their cell's mean (a fit with one intercept per cell); what a
    cell's average then blends is the part of its latents that varies with height alone.
    C_zz^-1 is the pseudo-inverse (singular values below ``rtol`` x the largest dropped): the low bands'
    sin / cos are nearly collinear over a room's heights, and all of them are constant when every pixel
    lies on the floor.  The value equals the R^2 of an ordinary least-squares fit.  Gradients flow into
    ``latents`` only."""
    lat = latents.permute(0, 2, 3, 1)[mask].double()  # [N, D]
    n = lat.shape[0]
    if n < 2 * bands + 2:
        return latents.sum().double() * 0
    z = height_features(heights_m.detach()[mask].double(), bands)  # [N, 2L]
    if cells is None:
        lc, zc = lat - lat.mean(0), z - z.mean(0)
    else:
        lc, zc = _centre_on_groups(lat, cells[mask]), _centre_on_groups(z, cells[mask])
    czz_inv = torch.linalg.pinv(zc.T @ zc / n, rtol=rtol, hermitian=True)
    czl = zc.T @ lc / n  # [2L, D]
    explained = (czl * (czz_inv @ czl)).sum()
    total = (lc ** 2).sum() / n
    return explained / total.clamp_min(1e-12)


def group_means(values: Tensor, groups: Tensor) -> tuple[Tensor, Tensor]:
    """``values`` [N, C] averaged per group (``groups`` [N] int ids): the means [G, C], one row per distinct
    id in ascending order, and each value's row ``inverse`` [N]."""
    _, inverse = torch.unique(groups, return_inverse=True)
    k = int(inverse.max()) + 1
    sums = values.new_zeros(k, values.shape[1]).index_add(0, inverse, values)
    counts = torch.bincount(inverse, minlength=k).to(values.dtype).unsqueeze(1)
    return sums / counts, inverse


def _centre_on_groups(values: Tensor, groups: Tensor) -> Tensor:
    """``values`` [N, C] minus the mean of their group (``groups`` [N] int ids)."""
    means, inverse = group_means(values, groups)
    return values - means[inverse]
