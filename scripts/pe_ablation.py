"""Which positional-encoding channels a trained PE encoder uses (:mod:`rnr.evaluation.pe_ablation`).

Builds the maps of a lane's (or the repository's) scenes with groups of gamma(q) channels zeroed and
renders the same frames from each:

    python scripts/pe_ablation.py --variant false_true --masks all none height cell
    python scripts/pe_ablation.py --lane runs/training_length/seed0/steps2400 --split train --scenes 6

Not a DVC stage; it prints one line per mask and writes ``--out`` (JSON) when given.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rnr.config import load_params
from rnr.data.store import load_split
from rnr.evaluation.pe_ablation import MASKS, evaluate_masks
from rnr.evaluation.seed_study import run_script, variant_from_tag
from rnr.io.atomic import atomic_write_json
from rnr.model import load_model
from rnr.reporting.recon_table import VARIANT_ORDER

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lane", type=Path, default=REPO,
                    help="a repository or lane with params.yaml, models/ and data/resized")
    ap.add_argument("--variant", default="false_true", choices=VARIANT_ORDER,
                    help="a PE variant; one without PE only with --masks all (the reference)")
    ap.add_argument("--split", default="test", choices=("test", "train"))
    ap.add_argument("--scenes", type=int, default=0, help="the first N scenes of the split (0 = all)")
    ap.add_argument("--stride", type=int, default=20, help="render every N-th frame of each scene")
    ap.add_argument("--masks", nargs="+", default=["all", "none", "height", "cell"], choices=MASKS)
    ap.add_argument("--out", type=Path, default=None, help="write the results here (JSON)")
    args = ap.parse_args(argv)
    if args.stride < 1 or args.scenes < 0:
        raise ValueError(f"--stride {args.stride} must be >= 1 and --scenes {args.scenes} >= 0")
    cfg = load_params(args.lane / "params.yaml")
    model = load_model(args.lane / "models" / "autoencoder" / f"{args.variant}.pt", cfg.model,
                       variant_from_tag(args.variant))
    split = load_split(args.lane / "data" / "resized", args.split, cache=1)  # reads only the scenes drawn
    scenes = [split[i] for i in range(min(args.scenes or len(split), len(split)))]
    results = evaluate_masks(model, scenes, cfg, args.masks, args.stride)
    for keep, row in results.items():
        print(f"{args.variant} {args.split} PE channels kept: {keep:9s} Full PSNR {row['psnr']:.2f} dB "
              f"SSIM {row['ssim']:.3f} ({row['frames']} frames)", flush=True)
    if args.out:
        atomic_write_json(args.out, {"lane": str(args.lane), "variant": args.variant, "split": args.split,
                                     "stride": args.stride, "scenes": len(scenes), "masks": results})
    return 0


if __name__ == "__main__":
    run_script(main, "pe_ablation")
