"""Table I over several training seeds (:mod:`rnr.evaluation.seed_study`).

Not a DVC stage: it multiplies the training time (each extra seed re-trains, maps and evaluates every
variant; about 9-10 min per variant and seed on the 2-core AMD EPYC with AVX-512 of the committed run).
The repository's own ``dvc repro`` supplies the seed in ``params.yaml``; every other seed runs in a lane
``<runs>/seed<N>`` (a copy of the repository's tracked files sharing its ``data/resized``).

    dvc repro resize                                   # the data the lanes share
    python scripts/seed_study.py run --seeds 1 2       # lanes runs/seed_study/seed1, seed2 (resumable)
    dvc repro recon_report                             # the repository's own seed (if not run yet)
    python scripts/seed_study.py table --seeds 0 1 2   # reports/seed_study.json, reports/tables/recon_seeds.md

Run it with nothing else on the CPU: the stages use every core.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from rnr.evaluation.seed_study import (
    lane_dir,
    markdown,
    params_seed,
    prepare_lane,
    read_results,
    run_lane,
    summarise,
)
from rnr.io.atomic import atomic_write_json, atomic_write_text
from rnr.reporting.recon_table import VARIANT_ORDER

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=("run", "table"))
    ap.add_argument("--seeds", type=int, nargs="+", required=True)
    ap.add_argument("--variants", nargs="+", default=list(VARIANT_ORDER), choices=VARIANT_ORDER)
    ap.add_argument("--runs", type=Path, default=REPO / "runs" / "seed_study", help="where the lanes live")
    ap.add_argument("--out", type=Path, default=REPO / "reports", help="table: where seed_study.json and "
                                                                         "tables/recon_seeds.md go")
    args = ap.parse_args(argv)
    own = params_seed(REPO)
    if args.command == "run":
        for seed in args.seeds:
            if seed == own:
                print(f"seed {seed} is params.yaml's: `dvc repro recon_report` runs it in the repository", flush=True)
                continue
            lane = prepare_lane(REPO, lane_dir(args.runs, seed), seed)
            run_lane(lane, args.variants, sys.executable)
        return 0
    roots = {s: (REPO if s == own else lane_dir(args.runs, s)) for s in args.seeds}
    summary = summarise(read_results(roots, args.variants))
    summary["roots"] = {str(s): os.path.relpath(r, REPO) for s, r in roots.items()}
    text = markdown(summary)
    atomic_write_json(args.out / "seed_study.json", summary)
    atomic_write_text(args.out / "tables" / "recon_seeds.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
