"""What a PE encoder takes from its positional encoding: Full PSNR with groups of gamma(q) channels zeroed.

The encoder's input gamma(q) (:mod:`rnr.mapping.positional`) has 6 L channels in the order
``[band, sin / cos, coordinate]`` with the coordinates (in-cell x, in-cell y, floor-relative height).
:func:`pe_channel_mask` keeps one group of them; :func:`masked_position` zeroes the rest at the
encoder's input while the maps are built, and :func:`evaluate_masks` renders the same frames from each
map.  A group whose removal costs little PSNR is one the trained encoder hardly uses.  Nothing is
retrained: the renderer is the one trained with every channel.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import torch
from torch import Tensor

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.evaluation.recon import build_scene_map, image_metrics, render_frame
from rnr.mapping.encoder import MapEncoder
from rnr.mapping.positional import position_channels
from rnr.model import RNRMapModel

MASKS = ("all", "none", "height", "cell", "low_bands")
"""all: every channel; none: no PE (zeros); height: the height's channels only; cell: the in-cell
position's only; low_bands: every coordinate's two lowest bands."""


def pe_channel_mask(bands: int, keep: str) -> Tensor:
    """[6 ``bands``] float mask over gamma(q)'s channels: 1 for the channels ``keep`` names (see :data:`MASKS`)."""
    channel = torch.arange(position_channels(bands))
    coordinate, band = channel % 3, channel // 6  # channel = band * 6 + (sin / cos) * 3 + coordinate
    masks = {"all": torch.ones_like(channel, dtype=torch.bool), "none": torch.zeros_like(channel, dtype=torch.bool),
             "height": coordinate == 2, "cell": coordinate < 2, "low_bands": band < 2}
    if keep not in masks:
        raise ValueError(f"unknown PE mask {keep!r}; one of {list(MASKS)}")
    return masks[keep].float()


@contextlib.contextmanager
def masked_position(encoder: MapEncoder, mask: Tensor) -> Iterator[MapEncoder]:
    """Within the block, ``encoder`` multiplies its position features [B, 6 L, H, W] by ``mask`` [6 L]."""
    if not encoder.pe:
        raise ValueError("this encoder takes no positional encoding (pe=False)")
    channels = position_channels(encoder.pe_bands)
    if mask.shape != (channels,):
        raise ValueError(f"mask {tuple(mask.shape)} does not match the encoder's {channels} PE channels")
    plain = encoder.forward

    def forward(rgb: Tensor, depth_m: Tensor, position: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
        return plain(rgb, depth_m, None if position is None else position * mask.view(1, -1, 1, 1).to(position))

    encoder.forward = forward
    try:
        yield encoder
    finally:
        del encoder.forward  # back to the class's method


def evaluate_masks(model: RNRMapModel, scenes: Sequence[SceneFrames], cfg: Config, masks: Sequence[str],
                   stride: int) -> dict[str, dict[str, Any]]:
    """Per mask: mean PSNR / SSIM over every ``stride``-th frame of ``scenes``, each rendered from the scene's
    map (its map frames) built with that mask, and the frame count.  ``all`` masks nothing, so it also
    evaluates a model without PE (every other mask needs a PE encoder)."""
    out = {}
    for keep in masks:
        rows = []
        unmasked = keep == "all"  # also the reference of an encoder without PE
        with (contextlib.nullcontext() if unmasked
              else masked_position(model.encoder, pe_channel_mask(model.encoder.pe_bands, keep))):
            for scene in scenes:
                gmap, _ = build_scene_map(model, scene, cfg)
                rows += [image_metrics(render_frame(model, gmap, scene, i)[0], scene.rgb[i])
                         for i in range(0, len(scene), stride)]
        out[keep] = {"psnr": float(np.mean([r["psnr"] for r in rows])),
                     "ssim": float(np.mean([r["ssim"] for r in rows])), "frames": len(rows)}
    return out
