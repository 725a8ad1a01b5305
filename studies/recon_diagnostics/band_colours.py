"""Per-cell, per-height-band colour tables: what a 2D map could hold about colour if it stored it exactly.

A scene's map frames are back-projected with their sensor depth; each registered pixel (the registration
filter of ``rnr.mapping.registration``) falls into a cell (eq. 1) and one of ``bands`` equal height bands of
``[map.height_min, map.height_max]``.  The table holds each (cell, band)'s mean colour and pixel count.
:func:`paint_frame` paints a frame from it at the frame's *true* 3D points (the sensor's depth: exact geometry),
an upper bound for any renderer conditioned on such a map; :func:`oracle_latents` turns the table into
"oracle latents" [D, U, V] (D = 4 bands: mean RGB and occupancy share per band) that a renderer can be trained on
with no encoder, which separates what the renderer can decode from what the encoder writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from rnr.config import MapConfig
from rnr.data.store import SceneFrames
from rnr.mapping.registration import MapGrid, backproject_frames, registration_cells
from rnr.model import frames_to_tensors


@dataclass
class BandTable:
    """``mean`` [U V bands, 3] colour in [0, 1] and ``count`` [U V bands] pixels per (cell, band) on ``grid``."""

    grid: MapGrid
    bands: int
    mean: torch.Tensor
    count: torch.Tensor


def height_band(z: torch.Tensor, cfg: MapConfig, bands: int) -> torch.Tensor:
    """Heights ``z`` [...] (metres) -> their band of ``bands`` equal bands of ``[cfg.height_min, cfg.height_max]``
    (int64, clamped to the first and last)."""
    share = (z - cfg.height_min) / (cfg.height_max - cfg.height_min)
    return torch.floor(share * bands).clamp(0, bands - 1).long()


def pixel_keys(scene: SceneFrames, frames: np.ndarray, grid: MapGrid, cfg: MapConfig,
               bands: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(colour [B, H, W, 3] in [0, 1], registered mask [B, H, W], key [B, H, W] = cell * bands + band) of
    ``frames`` of ``scene``; the key is meaningful where the mask is set."""
    rgb, depth, poses = frames_to_tensors(scene, frames)
    points = backproject_frames(depth, torch.from_numpy(scene.K.astype(np.float32)), poses)
    mask, u, v = registration_cells(points, depth, grid, cfg)
    key = (u.clamp(0, grid.size - 1) * grid.size + v.clamp(0, grid.size - 1)) * bands + height_band(points[..., 2], cfg,
                                                                                                    bands)
    return rgb.permute(0, 2, 3, 1), mask, key


def band_table(scene: SceneFrames, frames: np.ndarray, grid: MapGrid, cfg: MapConfig, bands: int) -> BandTable:
    """The :class:`BandTable` of ``frames`` (e.g. the scene's map frames)."""
    colour, mask, key = pixel_keys(scene, frames, grid, cfg, bands)
    n = grid.size * grid.size * bands
    count = torch.zeros(n).index_add(0, key[mask], torch.ones(int(mask.sum())))
    total = torch.zeros(n, 3).index_add(0, key[mask], colour[mask])
    return BandTable(grid, bands, total / count.clamp_min(1.0)[:, None], count)


def paint_frame(table: BandTable, scene: SceneFrames, i: int, cfg: MapConfig,
                fallback: np.ndarray) -> tuple[np.ndarray, float]:
    """Frame ``i`` painted from ``table`` at its true points: (uint8 [H, W, 3], share of pixels painted).

    Pixels that are not registered or fall into an empty (cell, band) keep ``fallback`` (uint8 [H, W, 3])."""
    image, painted = paint_frame_masked(table, scene, i, cfg, fallback)
    return image, float(painted.mean())


def paint_frame_masked(table: BandTable, scene: SceneFrames, i: int, cfg: MapConfig,
                       fallback: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`paint_frame` with the painted pixels' mask (bool [H, W]) instead of their share."""
    _, mask, key = pixel_keys(scene, np.array([i]), table.grid, cfg, table.bands)
    mask, key = mask[0], key[0]
    painted = mask & (table.count[key] > 0)
    out = fallback.astype(np.float32) / 255.0
    out[painted.numpy()] = table.mean[key[painted]].numpy()
    return (np.clip(out, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8), painted.numpy()


def oracle_latents(table: BandTable, latent_gain: float) -> torch.Tensor:
    """[4 bands, U, V]: per band the mean RGB and the share of the cell's pixels in that band, divided by
    ``latent_gain`` (the renderer multiplies latents by ``latent_rms sqrt(D)``, so these reach it in [0, 1])."""
    U, bands = table.grid.size, table.bands
    count = table.count.view(U * U, bands)
    share = count / count.sum(dim=1, keepdim=True).clamp_min(1.0)
    feats = torch.cat([table.mean.view(U * U, bands, 3), share[..., None]], dim=-1).reshape(U * U, 4 * bands)
    return (feats / latent_gain).T.reshape(4 * bands, U, U).contiguous()


def latent_gain(latent_rms: float, latent_dim: int) -> float:
    """The renderer's latent scale ``latent_rms sqrt(D)`` (``rnr.rendering.field.RadianceField``)."""
    return latent_rms * math.sqrt(latent_dim)
