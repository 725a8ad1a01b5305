"""The colour a trained encoder's latents carry over a scene's map frames (:mod:`rnr.mapping.colour_probe`).

``scripts/height_share.py`` prints it for a lane's models; the README ("What the encoder's PE does here")
has the figures."""

from __future__ import annotations

from torch import Tensor

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.evaluation.height_share import register_map_frames
from rnr.mapping import LocalMaps
from rnr.mapping.colour_probe import colour_r2
from rnr.model import RNRMapModel


def colour_shares(local: LocalMaps, rgb: Tensor) -> dict[str, float]:
    """``colour_r2`` (pixel latents against pixel colours) and ``colour_r2_cell`` (cells' mean latents against
    their mean colours, cells pooled over all the frames) of registered frames ``local`` with colours ``rgb``."""
    return {"colour_r2": colour_r2(local.latents, rgb, local.mask),
            "colour_r2_cell": colour_r2(local.latents, rgb, local.mask, local.cells)}


def scene_colour_r2(model: RNRMapModel, scene: SceneFrames, cfg: Config) -> dict[str, float]:
    """:func:`colour_shares` of ``scene``'s map frames (:func:`~rnr.evaluation.height_share.register_map_frames`)."""
    rgb, local = register_map_frames(model, scene, cfg)
    return colour_shares(local, rgb)
