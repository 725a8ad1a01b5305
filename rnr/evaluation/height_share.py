"""The height share of a trained encoder's latents over a scene's map frames (:mod:`rnr.mapping.height_share`).

``scripts/height_share.py`` prints it for a lane's models; the README ("What the encoder's PE does here")
has the figures."""

from __future__ import annotations

import numpy as np
import torch

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.mapping import grid_for_scene, height_r2, register_frames
from rnr.training.autoencoder import RNRMapModel, frames_to_tensors


@torch.no_grad()
def scene_height_share(model: RNRMapModel, scene: SceneFrames, cfg: Config) -> dict[str, float]:
    """``height_r2`` (all registered pixels) and ``height_r2_cell`` (within cells, each cell centred on its
    mean over all the map frames) of the latents of ``scene``'s map frames, encoded as one batch."""
    grid = grid_for_scene(scene.poses, cfg.model.map)
    rgb, depth, poses = frames_to_tensors(scene, np.asarray(scene.map_frames))
    local = register_frames(model.encoder, rgb, depth, torch.from_numpy(scene.K.astype(np.float32)), poses, grid,
                            cfg.model.map)
    bands = model.encoder.pe_bands
    return {"height_r2": float(height_r2(local.latents, local.heights, local.mask, bands)),
            "height_r2_cell": float(height_r2(local.latents, local.heights, local.mask, bands, local.cells))}
