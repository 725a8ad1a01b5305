"""Which positional-encoding channels a trained PE encoder uses: Full PSNR with groups of gamma(q) channels zeroed.

A one-off diagnostic, not a stage (docs/studies/pe-what-it-does.md).  The encoder's input gamma(q)
(:mod:`rnr.mapping.positional`) has 6 L channels in the order ``[band, sin / cos, coordinate]`` with the
coordinates (in-cell x, in-cell y, floor-relative height).  :func:`pe_channel_mask` keeps one group of them;
:func:`masked_position` zeroes the rest at the encoder's input while the maps are built, and
:func:`evaluate_masks` renders the same frames from each map.  A group whose removal costs little PSNR is one the
trained encoder hardly uses.  Nothing is retrained: the renderer is the one trained with every channel.

    python scripts/pe_ablation.py --variant false_true --masks all none height cell
    python scripts/pe_ablation.py --model 'studies/training_length/models/{variant}/2400.pt' --split train --scenes 6

It prints one line per mask and writes ``--out`` (JSON) when given.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from rnr.config import Config, load_params
from rnr.data.store import SceneFrames, load_split
from rnr.evaluation.recon import build_scene_map, image_metrics, render_frame
from rnr.io.atomic import atomic_write_json
from rnr.mapping.encoder import MapEncoder
from rnr.mapping.positional import position_channels
from rnr.model import RNRMapModel, Variant, load_model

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


TAGS = tuple(Variant(weight, pe).tag for weight in (False, True) for pe in (False, True))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--model", default="models/autoencoder/{variant}.pt",
                    help="the trained model ({variant} is replaced by --variant), e.g. a study's")
    ap.add_argument("--data", type=Path, default=Path("data/resized"), help="the resize stage's output")
    ap.add_argument("--variant", default="false_true", choices=TAGS,
                    help="a PE variant; one without PE only with --masks all (the reference)")
    ap.add_argument("--split", default="test", choices=("test", "train"))
    ap.add_argument("--scenes", type=int, default=0, help="the first N scenes of the split (0 = all)")
    ap.add_argument("--stride", type=int, default=20, help="render every N-th frame of each scene")
    ap.add_argument("--masks", nargs="+", default=["all", "none", "height", "cell"], choices=MASKS)
    ap.add_argument("--out", type=Path, default=None, help="write the results here (JSON)")
    args = ap.parse_args(argv)
    if args.stride < 1 or args.scenes < 0:
        ap.error(f"--stride {args.stride} must be >= 1 and --scenes {args.scenes} >= 0")
    cfg = load_params(args.params)
    weight, pe = (flag == "true" for flag in args.variant.split("_"))
    model_path = Path(args.model.format(variant=args.variant))
    model = load_model(model_path, cfg.model, Variant(weight, pe))
    split = load_split(args.data, args.split, cache=1)  # reads only the scenes drawn
    scenes = [split[i] for i in range(min(args.scenes or len(split), len(split)))]
    results = evaluate_masks(model, scenes, cfg, args.masks, args.stride)
    for keep, row in results.items():
        print(f"{args.variant} {args.split} PE channels kept: {keep:9s} Full PSNR {row['psnr']:.2f} dB "
              f"SSIM {row['ssim']:.3f} ({row['frames']} frames)", flush=True)
    if args.out:
        atomic_write_json(args.out, {"model": str(model_path), "variant": args.variant, "split": args.split,
                                     "stride": args.stride, "scenes": len(scenes), "masks": results})
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except ValueError as exc:  # ConfigError, DataError: a bad params file, model or data folder
        sys.exit(f"pe_ablation: {exc}")
