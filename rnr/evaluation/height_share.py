"""The height share of a trained encoder's latents over a scene's map frames (:mod:`rnr.mapping.height_share`).

``scripts/height_share.py`` prints it for a lane's models; the README ("What the encoder's PE does here")
has the figures."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.mapping import LocalMaps, grid_for_scene, height_r2, register_frames
from rnr.model import RNRMapModel, frames_to_tensors


@torch.no_grad()
def register_map_frames(model: RNRMapModel, scene: SceneFrames, cfg: Config) -> tuple[Tensor, LocalMaps]:
    """``scene``'s map frames encoded and registered as one batch: their rgb [B, 3, H, W] in [0, 1] and the
    :class:`~rnr.mapping.LocalMaps` (latents, heights, mask, cells) the probes read."""
    grid = grid_for_scene(scene.poses, cfg.model.map)
    rgb, depth, poses = frames_to_tensors(scene, np.asarray(scene.map_frames))
    local = register_frames(model.encoder, rgb, depth, torch.from_numpy(scene.K.astype(np.float32)), poses, grid,
                            cfg.model.map)
    return rgb, local


def height_shares(local: LocalMaps, bands: int) -> dict[str, float]:
    """``height_r2`` (all registered pixels) and ``height_r2_cell`` (within cells, each cell centred on its
    mean over all the frames) of registered frames ``local``, for an encoder with ``bands`` PE bands."""
    return {"height_r2": float(height_r2(local.latents, local.heights, local.mask, bands)),
            "height_r2_cell": float(height_r2(local.latents, local.heights, local.mask, bands, local.cells))}


def scene_height_share(model: RNRMapModel, scene: SceneFrames, cfg: Config) -> dict[str, float]:
    """:func:`height_shares` of the latents of ``scene``'s map frames (:func:`register_map_frames`)."""
    _, local = register_map_frames(model, scene, cfg)
    return height_shares(local, model.encoder.pe_bands)
