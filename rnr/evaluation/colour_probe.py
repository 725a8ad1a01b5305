"""The colour a trained encoder's latents carry over a scene's map frames (:mod:`rnr.mapping.colour_probe`).

``scripts/height_share.py`` prints it for a lane's models; the README ("What the encoder's PE does here")
has the figures."""

from __future__ import annotations

import numpy as np
import torch

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.mapping import grid_for_scene, register_frames
from rnr.mapping.colour_probe import colour_r2
from rnr.training.autoencoder import RNRMapModel, frames_to_tensors


@torch.no_grad()
def scene_colour_r2(model: RNRMapModel, scene: SceneFrames, cfg: Config) -> dict[str, float]:
    """``colour_r2`` (pixel latents against pixel colours) and ``colour_r2_cell`` (cells' mean latents against
    their mean colours, cells pooled over all the map frames) of ``scene``'s map frames, encoded as one batch."""
    grid = grid_for_scene(scene.poses, cfg.model.map)
    rgb, depth, poses = frames_to_tensors(scene, np.asarray(scene.map_frames))
    local = register_frames(model.encoder, rgb, depth, torch.from_numpy(scene.K.astype(np.float32)), poses, grid,
                            cfg.model.map)
    return {"colour_r2": colour_r2(local.latents, rgb, local.mask),
            "colour_r2_cell": colour_r2(local.latents, rgb, local.mask, local.cells)}
