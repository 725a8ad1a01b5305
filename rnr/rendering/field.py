"""The map-conditioned radiance field (GSN-style, locally conditioned).

A 3D point is described by the latent looked up in the map at its (x, y) and by a positional
encoding of its *local* coordinates: the in-cell fraction of x and y rescaled to [-1, 1) and the
height z scaled from [0, ``HEIGHT_RANGE``] m to [-1, 1]. Using in-cell rather than global x, y keeps
the field independent of where a map's origin lies (only the cell grid matters); height is global
because the floor is at z = 0 in every map.

Conditioning: FiLM, not GSN's StyleGAN2 modulation + demodulation. Each layer has an affine map
latent -> (``gamma``, ``beta``) and computes ``y = gamma * (W h) + beta`` (``gamma`` starts at 1,
``beta`` at 0). Measured on the 2-core CPU: on the overfit scene of ``tests/rendering`` both reach
the same PSNR (29-30 dB after 300 steps), while demodulation (``y = ((h s) W^T) / sqrt(s^2 (W^2)^T)``
per point: an extra matmul and four more full-size element-wise ops per layer) costs 25-40 % more
time per training step.

The latent enters the FiLM maps multiplied by ``latent_rms * sqrt(D)``. The encoder's latents have
unit L2 norm, an RMS of 1/sqrt(D) = 0.18 per dimension at D = 32, while ``nn.Linear``'s
initialisation expects inputs of RMS about 1. Unscaled, the 600-step default autoencoder (with the
earlier depth weight 0.1) learned almost no geometry from the map: test depth L1 0.72 m, renders of
a grey average room. Scaling alone fixed that for one training seed of three (0.30 m; 0.84 and
0.71 m for the others); with ``train_autoencoder.depth_weight`` 1.0 as well, 0.25-0.29 m for all three.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from rnr.config import RendererConfig

HEIGHT_RANGE = 3.0
"""Heights 0..HEIGHT_RANGE metres map to [-1, 1] before the positional encoding."""

DENSITY_BIAS = -3.0
"""Added before the density softplus so that a fresh field is nearly empty (softplus(-3) = 0.05 / m)."""


def height_band_weights(z: torch.Tensor, bands: int) -> torch.Tensor:
    """Hat functions of height: ``z`` [N] metres -> [N, bands] weights that sum to 1.

    Band b's centre is (b + 1/2) ``HEIGHT_RANGE`` / bands; a height between two centres is shared linearly between
    them, one below the first or above the last centre belongs to that band alone."""
    width = HEIGHT_RANGE / bands
    pos = (z / width - 0.5).clamp(0.0, bands - 1.0)  # [N] in band-centre units
    centres = torch.arange(bands, dtype=z.dtype, device=z.device)
    return (1.0 - (pos[:, None] - centres).abs()).clamp_min(0.0)


def positional_encoding(x: torch.Tensor, bands: int) -> torch.Tensor:
    """``x`` [N, C] -> [N, C (1 + 2 bands)]: ``x``, ``sin(2^k pi x)``, ``cos(2^k pi x)`` for k < ``bands``."""
    freqs = math.pi * 2.0 ** torch.arange(bands, dtype=x.dtype, device=x.device)
    angles = (x[..., None] * freqs).flatten(-2)  # [N, C * bands]
    return torch.cat([x, torch.sin(angles), torch.cos(angles)], dim=-1)


class FiLMLinear(nn.Module):
    """A linear layer conditioned by FiLM on a per-point latent: ``h`` [N, in], ``w`` [N, D] -> [N, out]."""

    def __init__(self, in_features: int, out_features: int, latent_dim: int):
        super().__init__()
        self.linear = nn.Linear(in_features, out_features, bias=False)  # beta's bias is the layer bias
        self.film = nn.Linear(latent_dim, 2 * out_features)
        with torch.no_grad():
            self.film.bias[:out_features] = 1.0  # gamma = 1, beta = 0 for a zero latent (empty cell)
            self.film.bias[out_features:] = 0.0

    def forward(self, h: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        gamma, beta = self.film(w).chunk(2, dim=-1)
        return torch.addcmul(beta, self.linear(h), gamma)


class RadianceField(nn.Module):
    """Density and colour of points conditioned on map latents.

    ``cfg.layers`` FiLM layers of ``cfg.width`` (leaky ReLU), the encoded input concatenated
    again before layer ``layers // 2`` when ``layers >= 4``; density head softplus(. + DENSITY_BIAS),
    colour head sigmoid. No view dependence.

    ``cfg.composite == "feature"``: the head gives a ``cfg.feature_dim`` feature per point instead of a
    colour, the renderer composites the features and :meth:`decode` turns the result into a colour
    (linear -> leaky ReLU -> linear -> sigmoid, width 64), as the original RNR-Map composites its NeRF's
    128-d features and decodes them by a 128 -> 64 -> 3 MLP. With ``"rgb"`` :meth:`decode` is the identity.

    ``cfg.colour_bands`` B > 0 adds to the colour (or feature) head's output, before the sigmoid, a linear read-out
    of the point's latent per height band, ``sum_b hat_b(z) A_b [latent, 1]`` (:func:`height_band_weights`; A_b
    zero at the start, so a fresh field's output is the one without it). Departure from GSN and RNR-Map (an MLP
    only): the map's colour per height is one linear map away from the pixel, where the FiLM MLP has to learn a
    height-gated read-out through volume rendering first. Why: a linear read-out of the trained encoders' map
    latents at the true surface holds about what their renders draw, far below what the map's pixels held
    (docs/studies/recon-diagnostics.md, section 10).
    """

    def __init__(self, cfg: RendererConfig, latent_dim: int):
        super().__init__()
        self.bands = cfg.pe_bands
        self.latent_gain = cfg.latent_rms * math.sqrt(latent_dim)
        self.skip = cfg.layers // 2 if cfg.layers >= 4 else None
        enc = 3 * (1 + 2 * cfg.pe_bands)
        ins = [enc] + [cfg.width + (enc if i == self.skip else 0) for i in range(1, cfg.layers)]
        self.layers = nn.ModuleList(FiLMLinear(i, cfg.width, latent_dim) for i in ins)
        self.density = nn.Linear(cfg.width, 1)
        self.feature = cfg.composite == "feature"
        self.color = nn.Linear(cfg.width, cfg.feature_dim if self.feature else 3)
        self.decoder = (nn.Sequential(nn.Linear(cfg.feature_dim, 64), nn.LeakyReLU(0.2), nn.Linear(64, 3))
                        if self.feature else None)
        self.colour_bands = cfg.colour_bands
        self.banded = None
        if self.colour_bands:  # made last, so the other layers draw the same initial weights as without it
            self.banded = nn.Linear(latent_dim, self.colour_bands * self.color.out_features)
            nn.init.zeros_(self.banded.weight)
            nn.init.zeros_(self.banded.bias)

    def encode(self, cell_xy: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Positional encoding of continuous cell coordinates ``cell_xy`` [N, 2] and heights ``z`` [N] -> [N, E]."""
        local = 2.0 * (cell_xy - torch.floor(cell_xy)) - 1.0
        height = z[:, None] * (2.0 / HEIGHT_RANGE) - 1.0
        return positional_encoding(torch.cat([local, height], dim=-1), self.bands)

    def forward(self, latent: torch.Tensor, cell_xy: torch.Tensor,
                z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``latent`` [N, D] map latents (norm <= 1), ``cell_xy`` [N, 2] = (xy - origin) / cell_size, ``z`` [N] m.

        Returns (``sigma`` [N] density per metre, ``rgb`` [N, 3] in [0, 1]); with ``composite = feature``
        the second is the raw feature [N, feature_dim] (colour: :meth:`decode`).
        """
        latent = latent * self.latent_gain
        x = self.encode(cell_xy, z)
        h = x
        for i, layer in enumerate(self.layers):
            if i == self.skip:
                h = torch.cat([h, x], dim=-1)
            h = F.leaky_relu(layer(h, latent), 0.2)
        sigma = F.softplus(self.density(h)[:, 0] + DENSITY_BIAS)
        out = self.color(h)
        if self.banded is not None:
            per_band = self.banded(latent).view(len(latent), self.colour_bands, -1)  # [N, B, C]
            out = out + (height_band_weights(z, self.colour_bands)[:, :, None] * per_band).sum(dim=1)
        return sigma, out if self.feature else torch.sigmoid(out)

    def decode(self, radiance: torch.Tensor) -> torch.Tensor:
        """Composited (or per-point) field output [..., C] -> colour [..., 3] in [0, 1] (identity for ``rgb``)."""
        if self.decoder is None:
            return radiance
        return torch.sigmoid(self.decoder(radiance))
