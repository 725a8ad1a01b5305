"""Where Table II's distance error comes from, recomputed from the per-frame tracks of ``eval_localization``.

``eval_localization`` reports the breakdown itself (``error_breakdown`` in ``reports/localization.json``, a table
in ``reports/README.md``); this script recomputes it from ``data/localization/tracks.npz`` (also from a run made
before the breakdown existed: its tracks lack the filter's convergence flags, so "confidently wrong" is n/a) and
lists every scene's failures of one method:

    python scripts/loc_breakdown.py                              # Table II's methods; scenes of rnr_map_pp_pf
    python scripts/loc_breakdown.py --scenes rnr_map --json runs/loc_breakdown.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from rnr.config import load_params
from rnr.evaluation.error_breakdown import failure_runs, load_tracks, method_breakdowns
from rnr.evaluation.localization import METHODS
from rnr.io.atomic import atomic_write_json
from rnr.reporting.localization_table import error_breakdown_markdown, error_breakdown_metrics

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tracks", type=Path, default=REPO / "data/localization/tracks.npz")
    ap.add_argument("--params", type=Path, default=REPO / "params.yaml", help="for localization.success_m")
    ap.add_argument("--scenes", default="rnr_map_pp_pf", choices=METHODS, help="list this method's failures per scene")
    ap.add_argument("--json", type=Path, help="also write the breakdown, per scene too, here")
    args = ap.parse_args(argv)
    if not args.tracks.exists():
        sys.exit(f"{args.tracks} does not exist: run `dvc repro eval_localization` first")
    success_m = load_params(args.params).eval_localization.success_m
    tracks = load_tracks(args.tracks)
    out = method_breakdowns(tracks, METHODS, success_m)
    print(error_breakdown_markdown(error_breakdown_metrics({"error_breakdown": out}, args.tracks)))
    print(f"Failed frames of {args.scenes} (position in the sequence: first frame + length of each run):")
    for scene, methods in sorted(tracks.items()):
        e = methods[args.scenes]["e_dist"]
        runs = failure_runs(np.asarray(e) >= success_m)
        worst = f", worst {e.max():.2f} m" if runs else ""
        print(f"  {scene}: {len(e)} frames, e_dist {e.mean():.3f} m, runs {runs or 'none'}{worst}")
    if args.json:
        atomic_write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
