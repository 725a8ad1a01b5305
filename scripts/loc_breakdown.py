"""Where Table II's e_dist and RR come from: start-up frames, steady state and failures, per method.

Reads the per-frame tracks ``eval_localization`` wrote (:mod:`rnr.evaluation.error_breakdown`):

    dvc repro eval_localization
    python scripts/loc_breakdown.py                      # the first 10 frames of each sequence count as start-up
    python scripts/loc_breakdown.py --warmup 5 --json runs/loc_breakdown.json

Not a stage: it adds nothing to the pipeline's outputs, it explains them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rnr.config import load_params
from rnr.evaluation.error_breakdown import breakdown_markdown, load_tracks, method_breakdowns
from rnr.evaluation.localization import METHODS
from rnr.io.atomic import atomic_write_json

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tracks", type=Path, default=REPO / "data/localization/tracks.npz")
    ap.add_argument("--params", type=Path, default=REPO / "params.yaml", help="for localization.success_m")
    ap.add_argument("--warmup", type=int, default=10, help="frames at the start of each sequence counted as start-up")
    ap.add_argument("--json", type=Path, help="also write the breakdown (with per-scene parts) here")
    args = ap.parse_args(argv)
    if not args.tracks.exists():
        sys.exit(f"{args.tracks} does not exist: run `dvc repro eval_localization` first")
    success_m = load_params(args.params).localization.success_m
    out = method_breakdowns(load_tracks(args.tracks), METHODS, success_m, args.warmup)
    print(breakdown_markdown(out, args.warmup, success_m))
    if args.json:
        atomic_write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
