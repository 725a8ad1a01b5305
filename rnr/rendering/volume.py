"""Samples along rays and alpha compositing (NeRF quadrature, no hierarchical pass)."""

from __future__ import annotations

import torch


def sample_depths(near: float, far: float, n: int, R: int, stratified: bool,
                  generator: torch.Generator | None = None, device: torch.device | str = "cpu") -> torch.Tensor:
    """Distances along ``R`` rays in ``n`` uniform bins of ``[near, far]`` -> ``t`` [R, n], increasing.

    ``stratified`` (training): one uniform draw inside each bin from ``generator`` (on ``device``;
    None: the global RNG); otherwise the bin midpoints, the same for every ray (evaluation).
    """
    bins = torch.arange(n, device=device, dtype=torch.float32)
    if stratified:
        offset = torch.rand(R, n, generator=generator, device=device)
    else:
        offset = torch.full((R, n), 0.5, device=device)
    return near + (far - near) * (bins + offset) / n


def composite(sigma: torch.Tensor, rgb: torch.Tensor, t: torch.Tensor,
              far: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Alpha-composite samples front to back.

    ``sigma`` [R, n] densities (1/m), ``rgb`` [R, n, C] (colour, C = 3, or a feature to decode afterwards),
    ``t`` [R, n] increasing distances, ``far`` the end of the ray's range -> (``rgb`` [R, C], ``depth`` [R],
    ``acc`` [R], ``weights`` [R, n]).
    Sample i stands for ``[t_i, t_{i+1})``, the last one for ``[t_{n-1}, far]``. ``alpha_i = 1 - exp(-sigma_i
    delta_i)``, ``w_i = alpha_i prod_{j<i} (1 - alpha_j)``; ``acc = sum w <= 1``. The background is black
    (colour weighted by ``1 - acc`` is zero) and ``depth = sum w t`` is *not* normalised by ``acc`` (as GSN):
    a transparent ray reads depth 0, so the depth loss itself pushes rays to become opaque.
    """
    delta = torch.cat([t[:, 1:] - t[:, :-1], (far - t[:, -1:]).clamp_min(0.0)], dim=-1)
    tau = sigma * delta  # optical thickness of each interval
    before = torch.cat([torch.zeros_like(tau[:, :1]), torch.cumsum(tau, dim=-1)[:, :-1]], dim=-1)
    weights = torch.exp(-before) * -torch.expm1(-tau)
    return (weights[..., None] * rgb).sum(dim=1), (weights * t).sum(dim=-1), weights.sum(dim=-1), weights
