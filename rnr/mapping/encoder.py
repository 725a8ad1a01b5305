"""The RNR-Map++ encoder: RGB-D (+ gamma(q)) to per-pixel latents C_t and weight logits B_t (eqs. 5-7).

Architecture (sized for a CPU, about 0.25 M parameters at width 64): a 3x3 conv stem with leaky ReLU,
one residual block at full resolution, one stride-2 residual block and one more residual block at
half resolution, bilinear upsampling of that branch back to the exact input size, added to the
full-resolution features, then 1x1 heads.  The receptive field is about 21 pixels, a few times the
original RNR-Map's, while one latent per pixel keeps C_t in R^{H x W x D} as the paper writes.
There is no batch normalisation, so a frame's latents do not depend on the other frames of a batch.

Latents are L2-normalised per pixel, as in the original RNR-Map: every pixel then contributes a
unit vector and a map cell holds a convex combination of them, so the weight logits alone decide
how much a pixel counts.  The logit head starts at zero, so beta starts uniform over the valid
pixels and the weighted map starts as the original's plain mean.

The logits are bounded (``logit_bound`` x tanh).  Softmax fixes neither their common mode nor, with
Adam's lr-sized steps, how fast their contrast grows; at the full learning rate the head reaches the
bound within about 100 steps and stays there (every logit at +bound: beta uniform; or at +-bound: a
hard mask), where tanh passes no gradient.  ``train_autoencoder.logit_l2`` (a restoring force),
``train_autoencoder.logit_lr_scale`` and ``center_logits`` are the remedies measured in
``docs/studies/weight-head.md``.

``pe_free_dim`` K > 0 (with PE only): the first K latent channels come from a second tower of the same shape that
sees RGB-D only, the other D - K from the PE tower; each part is L2-normalised and scaled to a norm of
sqrt(K / D) and sqrt((D - K) / D), so a pixel's latent still has unit norm.  Departure from eq. 7, where one network
maps I + gamma(q) to C_t: measured with PE, the trained latents spend most of their variance on the pixel's height
and a map cell's average keeps little of its colour (docs/studies/recon-diagnostics.md, sections 10-11); the second
tower keeps a fixed share of every latent free of gamma(q).  The weight logits come from the PE tower.

``pe_init``: with ``shared`` (PyTorch's default) the PE channels set the stem's initial scale; with
``zero`` (:func:`init_stem_without_pe`) the RGB-D weights start as in the encoder without PE and the
PE weights at 0.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from rnr.config import EncoderConfig
from rnr.mapping.positional import position_channels

DEPTH_SCALE_M = 10.0
"""Depth in metres is divided by this (the resize stage's range) before entering the network."""


class ResidualBlock(nn.Module):
    """Two 3x3 convs with a (1x1 when the shape changes) skip: [B, c_in, H, W] -> [B, c_out, H/stride, W/stride]."""

    def __init__(self, c_in: int, c_out: int, stride: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, padding=1)
        self.skip = nn.Identity() if stride == 1 and c_in == c_out else nn.Conv2d(c_in, c_out, 1, stride=stride)

    def forward(self, x: Tensor) -> Tensor:
        y = self.conv2(F.leaky_relu(self.conv1(x), 0.2))
        return F.leaky_relu(y + self.skip(x), 0.2)


def init_stem_without_pe(stem: nn.Conv2d, rgbd_channels: int) -> None:
    """Re-initialise ``stem`` [w, rgbd + P, 3, 3] so that its RGB-D weights and bias are drawn as
    PyTorch draws them for a conv over the RGB-D channels alone, and its P positional-encoding
    weights are 0.

    PyTorch's default bound is 1 / sqrt(fan_in), so adding 6 L = 36 PE channels to 4 RGB-D ones
    shrinks every initial RGB-D weight 3.2 x, while the PE channels (sin / cos in [-1, 1]) carry most
    of the stem's input variance.  With this init a PE encoder starts as the encoder without PE, and
    the PE weights still get gradients (their inputs are not 0), so they grow as far as they help.
    """
    with torch.random.fork_rng(devices=[]):  # the layers built after the stem draw what they drew before
        plain = nn.Conv2d(rgbd_channels, stem.out_channels, stem.kernel_size, padding=stem.padding)
    with torch.no_grad():
        stem.weight.zero_()
        stem.weight[:, :rgbd_channels] = plain.weight
        stem.bias.copy_(plain.bias)


class EncoderTower(nn.Module):
    """The convolutional trunk: [B, c_in, H, W] -> features [B, width, H, W] (full-resolution branch plus the
    upsampled half-resolution one)."""

    def __init__(self, c_in: int, width: int):
        super().__init__()
        self.stem = nn.Conv2d(c_in, width, 3, padding=1)
        self.full = ResidualBlock(width, width)
        self.down = ResidualBlock(width, width, stride=2)
        self.coarse = ResidualBlock(width, width)

    def forward(self, x: Tensor) -> Tensor:
        return trunk_features(self, x)


def trunk_features(trunk: nn.Module, x: Tensor) -> Tensor:
    """The trunk of ``trunk`` (a module with ``stem``, ``full``, ``down`` and ``coarse``: an :class:`EncoderTower` or
    the :class:`MapEncoder` itself, whose layers keep their names for saved models) on ``x`` [B, c_in, H, W]."""
    full = trunk.full(F.leaky_relu(trunk.stem(x), 0.2))
    coarse = trunk.coarse(trunk.down(full))
    return full + F.interpolate(coarse, size=full.shape[-2:], mode="bilinear", align_corners=False)


class MapEncoder(nn.Module):
    """Encoder of F_reg: (rgb, depth, gamma(q)) -> (C_t [B, D, H, W], B_t [B, H, W] or None).

    ``weight``: also predict the weight logits B_t (RNR-Map++'s weighted map); ``pe``: take the
    positional encoding ``pixel_position_encoding(...)`` [B, 6 L, H, W] as extra input channels.
    """

    def __init__(self, cfg: EncoderConfig, *, weight: bool, pe: bool):
        super().__init__()
        self.latent_dim, self.weight, self.pe, self.pe_bands = cfg.latent_dim, weight, pe, cfg.pe_bands
        self.in_channels = 4 + (position_channels(cfg.pe_bands) if pe else 0)
        w = cfg.width
        self.stem = nn.Conv2d(self.in_channels, w, 3, padding=1)
        self.full = ResidualBlock(w, w)
        self.down = ResidualBlock(w, w, stride=2)
        self.coarse = ResidualBlock(w, w)
        self.latent_head = nn.Conv2d(w, cfg.latent_dim, 1)
        self.logit_head = nn.Conv2d(w, 1, 1) if weight else None
        self.logit_bound, self.center_logits = cfg.logit_bound, cfg.center_logits
        if pe and cfg.pe_init == "zero":
            init_stem_without_pe(self.stem, rgbd_channels=4)
        if self.logit_head is not None:
            nn.init.zeros_(self.logit_head.weight)
            nn.init.zeros_(self.logit_head.bias)
        self.pe_free_dim = cfg.pe_free_dim if pe else 0
        self.pe_free = self.pe_free_head = None
        if self.pe_free_dim:  # made last, so the PE tower draws the same initial weights as without it
            if self.pe_free_dim >= cfg.latent_dim:
                raise ValueError(f"pe_free_dim ({self.pe_free_dim}) must be below latent_dim ({cfg.latent_dim})")
            self.latent_head = nn.Conv2d(w, cfg.latent_dim - self.pe_free_dim, 1)
            self.pe_free = EncoderTower(4, w)
            self.pe_free_head = nn.Conv2d(w, self.pe_free_dim, 1)

    def forward(self, rgb: Tensor, depth_m: Tensor, position: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
        """``rgb`` [B, 3, H, W] in [0, 1]; ``depth_m`` [B, 1, H, W] metres (0 or non-finite = invalid,
        fed as 0); ``position`` [B, P, H, W] gamma features, required iff ``pe``.

        Returns latents C_t [B, D, H, W] (unit L2 norm per pixel) and logits B_t [B, H, W] (None
        without ``weight``).
        """
        if self.pe != (position is not None):
            raise ValueError(f"this encoder has pe={self.pe}: pass position features "
                             f"{'[B, P, H, W]' if self.pe else 'None'}")
        depth = torch.nan_to_num(depth_m, nan=0.0, posinf=0.0, neginf=0.0) / DEPTH_SCALE_M
        x = torch.cat([rgb, depth] + ([position] if position is not None else []), dim=1)
        if x.shape[1] != self.in_channels:
            raise ValueError(f"encoder input has {x.shape[1]} channels, expected {self.in_channels} "
                             "(rgb [B,3,H,W], depth [B,1,H,W], position [B,6L,H,W])")
        feats = trunk_features(self, x)
        latents = F.normalize(self.latent_head(feats), dim=1)
        if self.pe_free is not None:
            share = self.pe_free_dim / self.latent_dim
            free = F.normalize(self.pe_free_head(self.pe_free(x[:, :4])), dim=1)
            latents = torch.cat([free * share ** 0.5, latents * (1.0 - share) ** 0.5], dim=1)
        logits = None
        if self.logit_head is not None:
            # bounded logits: beta of any registered pixel stays >= exp(-2 bound) / (H W), so the
            # softmax cannot collapse onto a few pixels and leave most cells with a weight that
            # underflows to 0 (seen with unbounded logits: 17 observed cells per map instead of 455).
            # Softmax ignores a per-image constant, so nothing in the loss holds the raw logits'
            # common mode; ``center_logits`` removes it before the bound, where it would otherwise
            # drift into the flat part of tanh and leave every pixel at +bound (beta uniform)
            raw = self.logit_head(feats)[:, 0]
            if self.center_logits:
                raw = raw - raw.mean(dim=(1, 2), keepdim=True)
            bound = self.logit_bound
            logits = bound * torch.tanh(raw / bound)
        return latents, logits
