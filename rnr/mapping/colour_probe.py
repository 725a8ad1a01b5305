"""How much of the pixels' colour the encoder's latents carry, read out linearly.

The renderer decodes colour from a map cell's latent through an MLP; a linear probe is a lower bound
on what it can read.  :func:`colour_r2` is the share of the colours' variance that a least-squares fit
on the latents (plus a constant) explains,

    R^2 = tr(C_cl C_ll^+ C_lc) / tr(C_cc)

with C the (co)variances of the centred latents l [N, D] and colours c [N, 3] over the registered
pixels of a batch of frames, or, with ``cells``, over map cells: each cell's mean latent against its
pixels' mean colour (what one cell of the map, an average over its pixels, can say about their colour).
"""

from __future__ import annotations

import torch
from torch import Tensor

from rnr.mapping.height_share import group_means


def colour_r2(latents: Tensor, rgb: Tensor, mask: Tensor, cells: Tensor | None = None,
              rtol: float = 1e-10) -> float:
    """Share of the colours' variance explained by a linear fit on the latents.

    ``latents`` [B, D, H, W], ``rgb`` [B, 3, H, W], ``mask`` [B, H, W] bool (the registered pixels);
    ``cells`` [B, H, W] int64 (each pixel's map cell): fit the cells' mean latents to their mean colours
    instead of pixels to pixels.  Returns R^2 in [0, 1] (the R^2 of ordinary least squares; 0 with fewer
    samples than latent dimensions + 2).  C_ll^+ is the pseudo-inverse (singular values below ``rtol`` x
    the largest dropped)."""
    lat = latents.permute(0, 2, 3, 1)[mask].double()  # [N, D]
    col = rgb.permute(0, 2, 3, 1)[mask].double()  # [N, 3]
    if cells is not None and lat.shape[0] > 0:
        means, _ = group_means(torch.cat([lat, col], dim=1), cells[mask])  # one grouping for both
        lat, col = means[:, :-3], means[:, -3:]
    n, d = lat.shape
    if n < d + 2:
        return 0.0
    lc, cc = lat - lat.mean(0), col - col.mean(0)
    cll_inv = torch.linalg.pinv(lc.T @ lc / n, rtol=rtol, hermitian=True)
    clc = lc.T @ cc / n  # [D, 3]
    explained = (clc * (cll_inv @ clc)).sum()
    total = (cc ** 2).sum() / n
    return float(explained / total.clamp_min(1e-12))
