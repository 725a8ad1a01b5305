"""What a trained encoder's latents hold: how much of them the pixels' heights alone explain
(:mod:`rnr.evaluation.height_share`), and how much of the pixels' colour a linear fit on them recovers
(:mod:`rnr.evaluation.colour_probe`).

For each of the first ``--scenes`` scenes of a split, encodes the scene's map frames (the 10 % the maps
are built from) and prints, as the mean over the scenes, the share of the latents' variance that a linear
fit on gamma(z) explains, over all registered pixels and within map cells (each cell centred on its mean
over all map frames), and the share of the colours' variance that a linear fit on the latents explains,
per pixel and per cell (a cell's mean latent against its pixels' mean colour):

    python scripts/height_share.py --lane runs/training_length/seed0/steps2400 --variants false_false false_true

Not a DVC stage; ``--out`` writes the results as JSON.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rnr.config import load_params
from rnr.data.store import load_split
from rnr.evaluation.colour_probe import colour_shares
from rnr.evaluation.height_share import height_shares, register_map_frames
from rnr.evaluation.seed_study import run_script, variant_from_tag
from rnr.io.atomic import atomic_write_json
from rnr.model import load_model
from rnr.reporting.recon_table import VARIANT_ORDER

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lane", type=Path, default=REPO,
                    help="a repository or lane with params.yaml, models/ and data/resized")
    ap.add_argument("--variants", nargs="+", default=list(VARIANT_ORDER), choices=VARIANT_ORDER)
    ap.add_argument("--split", default="test", choices=("test", "train"))
    ap.add_argument("--scenes", type=int, default=3, help="the first N scenes of the split (0 = all)")
    ap.add_argument("--out", type=Path, default=None, help="write the results here (JSON)")
    args = ap.parse_args(argv)
    if args.scenes < 0:
        raise ValueError(f"--scenes {args.scenes} must be >= 0")
    cfg = load_params(args.lane / "params.yaml")
    split = load_split(args.lane / "data" / "resized", args.split, cache=1)
    scenes = range(min(args.scenes or len(split), len(split)))
    results = {}
    for tag in args.variants:
        model = load_model(args.lane / "models" / "autoencoder" / f"{tag}.pt", cfg.model, variant_from_tag(tag))
        rows = []
        for i in scenes:  # one encoding of the map frames serves both probes
            rgb, local = register_map_frames(model, split[i], cfg)
            rows.append(height_shares(local, model.encoder.pe_bands) | colour_shares(local, rgb))
        r = results[tag] = {k: float(np.mean([row[k] for row in rows])) for k in rows[0]} | {"scenes": len(rows)}
        print(f"{tag} {args.split}: latents' variance explained by height {r['height_r2']:.3f} over all pixels, "
              f"{r['height_r2_cell']:.3f} within cells; colour variance explained by the latents {r['colour_r2']:.3f} "
              f"per pixel, {r['colour_r2_cell']:.3f} per cell ({len(rows)} scenes)", flush=True)
    if args.out:
        atomic_write_json(args.out, {"lane": str(args.lane), "split": args.split, "variants": results})
    return 0


if __name__ == "__main__":
    run_script(main, "height_share")
