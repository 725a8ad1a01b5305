"""What a trained encoder's latents hold: how much of them the pixels' heights alone explain
(:func:`height_shares`, :mod:`rnr.mapping.height_share`), and how much of the pixels' colour a linear fit on them
recovers (:func:`colour_shares`, :mod:`rnr.mapping.colour_probe`).

A one-off diagnostic, not a stage (docs/studies/pe-what-it-does.md).  For each of the first ``--scenes`` scenes of
a split, encodes the scene's map frames (the 10 % the maps are built from) and prints, as the mean over the scenes,
the share of the latents' variance that a linear fit on gamma(z) explains, over all registered pixels and within
map cells (each cell centred on its mean over all map frames), and the share of the colours' variance that a
linear fit on the latents explains, per pixel and per cell (a cell's mean latent against its pixels' mean colour):

    python scripts/height_share.py --variants false_false false_true
    python scripts/height_share.py --models 'studies/training_length/models/{variant}/2400.pt'

``--out`` writes the results as JSON.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from rnr.config import Config, load_params
from rnr.data.store import SceneFrames, load_split
from rnr.io.atomic import atomic_write_json
from rnr.mapping import LocalMaps, grid_for_scene, height_r2, register_frames
from rnr.mapping.colour_probe import colour_r2
from rnr.model import RNRMapModel, Variant, frames_to_tensors, load_model

TAGS = tuple(Variant(weight, pe).tag for weight in (False, True) for pe in (False, True))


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


def colour_shares(local: LocalMaps, rgb: Tensor) -> dict[str, float]:
    """``colour_r2`` (pixel latents against pixel colours) and ``colour_r2_cell`` (cells' mean latents against
    their mean colours, cells pooled over all the frames) of registered frames ``local`` with colours ``rgb``."""
    return {"colour_r2": colour_r2(local.latents, rgb, local.mask),
            "colour_r2_cell": colour_r2(local.latents, rgb, local.mask, local.cells)}


def scene_colour_r2(model: RNRMapModel, scene: SceneFrames, cfg: Config) -> dict[str, float]:
    """:func:`colour_shares` of ``scene``'s map frames (:func:`register_map_frames`)."""
    rgb, local = register_map_frames(model, scene, cfg)
    return colour_shares(local, rgb)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--models", default="models/autoencoder/{variant}.pt",
                    help="the trained models ({variant} is replaced by each variant), e.g. a study's")
    ap.add_argument("--data", type=Path, default=Path("data/resized"), help="the resize stage's output")
    ap.add_argument("--variants", nargs="+", default=list(TAGS), choices=TAGS)
    ap.add_argument("--split", default="test", choices=("test", "train"))
    ap.add_argument("--scenes", type=int, default=3, help="the first N scenes of the split (0 = all)")
    ap.add_argument("--out", type=Path, default=None, help="write the results here (JSON)")
    args = ap.parse_args(argv)
    if args.scenes < 0:
        ap.error(f"--scenes {args.scenes} must be >= 0")
    cfg = load_params(args.params)
    split = load_split(args.data, args.split, cache=1)
    scenes = range(min(args.scenes or len(split), len(split)))
    results = {}
    for tag in args.variants:
        weight, pe = (flag == "true" for flag in tag.split("_"))
        model = load_model(Path(args.models.format(variant=tag)), cfg.model, Variant(weight, pe))
        rows = []
        for i in scenes:  # one encoding of the map frames serves both probes
            rgb, local = register_map_frames(model, split[i], cfg)
            rows.append(height_shares(local, model.encoder.pe_bands) | colour_shares(local, rgb))
        r = results[tag] = {k: float(np.mean([row[k] for row in rows])) for k in rows[0]} | {"scenes": len(rows)}
        print(f"{tag} {args.split}: latents' variance explained by height {r['height_r2']:.3f} over all pixels, "
              f"{r['height_r2_cell']:.3f} within cells; colour variance explained by the latents {r['colour_r2']:.3f} "
              f"per pixel, {r['colour_r2_cell']:.3f} per cell ({len(rows)} scenes)", flush=True)
    if args.out:
        atomic_write_json(args.out, {"models": args.models, "split": args.split, "variants": results})
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except ValueError as exc:  # ConfigError, DataError: a bad params file, model or data folder
        sys.exit(f"height_share: {exc}")
