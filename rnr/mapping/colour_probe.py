"""How much of the pixels' colour the encoder's latents carry, read out linearly.

The renderer decodes colour from a map cell's latent through an MLP; a linear probe is a lower bound
on what it can read.  :func:`colour_r2` is the share of the colours' variance that a least-squares fit
on the latents (plus a constant) explains,

    R^2 = tr(C_cl C_ll^+ C_lc) / tr(C_cc)

with C the (co)variances of the centred latents l [N, D] and colours c [N, 3] over the registered
pixels of a batch of frames, or, with ``cells``, over map cells: each cell's mean latent against its
pixels' mean colour (what one cell of the map, an average over its pixels, can say about their colour).
A linear read-out commutes with the average, so colour that the pixels' latents carry linearly the
cells' mean latents carry too.  ``train_autoencoder.colour_retention`` penalises 1 - R^2 per pixel.
"""

from __future__ import annotations

import torch
from torch import Tensor

from rnr.mapping.height_share import group_means


def colour_share(latents: Tensor, rgb: Tensor, mask: Tensor, cells: Tensor | None = None,
                 rtol: float = 1e-10, ridge: float = 0.0) -> Tensor:
    """Share of the colours' variance explained by a linear fit on the latents, differentiable in ``latents``.

    ``latents`` [B, D, H, W], ``rgb`` [B, 3, H, W], ``mask`` [B, H, W] bool (the registered pixels);
    ``cells`` [B, H, W] int64 (each pixel's map cell): fit the cells' mean latents to their mean colours
    instead of pixels to pixels.  Returns R^2 in [0, 1], a float64 scalar (the R^2 of ordinary least
    squares; 0 with fewer samples than latent dimensions + 2).  With ``ridge`` 0, C_ll^+ is the
    pseudo-inverse (singular values below ``rtol`` x the largest dropped); with ``ridge`` > 0 it is
    (C_ll + ridge tr(C_ll) / D I)^-1 instead, a ridge fit whose gradient stays bounded where C_ll is
    nearly singular (what ``train_autoencoder.colour_retention`` differentiates)."""
    lat = latents.permute(0, 2, 3, 1)[mask].double()  # [N, D]
    col = rgb.detach().permute(0, 2, 3, 1)[mask].double()  # [N, 3]
    if cells is not None and lat.shape[0] > 0:
        means, _ = group_means(torch.cat([lat, col], dim=1), cells[mask])  # one grouping for both
        lat, col = means[:, :-3], means[:, -3:]
    n, d = lat.shape
    if n < d + 2:
        return latents.sum().double() * 0
    lc, cc = lat - lat.mean(0), col - col.mean(0)
    cll = lc.T @ lc / n
    clc = lc.T @ cc / n  # [D, 3]
    if ridge > 0:
        eye = torch.eye(d, dtype=cll.dtype, device=cll.device)
        fit = torch.linalg.solve(cll + ridge * (torch.trace(cll) / d).clamp_min(1e-12) * eye, clc)
    else:
        fit = torch.linalg.pinv(cll, rtol=rtol, hermitian=True) @ clc
    explained = (clc * fit).sum()
    total = (cc ** 2).sum() / n
    return explained / total.clamp_min(1e-12)


def colour_r2(latents: Tensor, rgb: Tensor, mask: Tensor, cells: Tensor | None = None,
              rtol: float = 1e-10) -> float:
    """:func:`colour_share` (ordinary least squares) as a float: the training history's ``colour_r2`` and
    ``colour_r2_cell`` and the probe of ``scripts/height_share.py``."""
    with torch.no_grad():
        return float(colour_share(latents, rgb, mask, cells, rtol))
