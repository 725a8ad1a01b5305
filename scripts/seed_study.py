"""Table I over several training seeds (:mod:`rnr.evaluation.seed_study`).

Not a DVC stage: it multiplies the training time (each extra seed re-trains, maps and evaluates every
variant; measured on 2026-12-21 on a 2-core AMD EPYC (Zen 4): about 10 min per variant and seed while the host
was fast, 21 min while it was slow).
The repository's own ``dvc repro`` supplies the seed in ``params.yaml``; every other seed runs in a lane
``<runs>/seed<N>`` (a copy of the repository's tracked files sharing its ``data/resized``).

    dvc repro resize                                   # the data the lanes share
    python scripts/seed_study.py run --seeds 1 2       # lanes runs/seed_study/seed1, seed2 (resumable)
    dvc repro recon_report                             # the repository's own seed (if not run yet)
    python scripts/seed_study.py table --seeds 0 1 2   # reports/seed_study.json, reports/tables/recon_seeds.md

Another setting over seeds, every seed in its own lane (the repository's seed too):

    python scripts/seed_study.py run --seeds 0 1 2 --set train_autoencoder.steps=1800 --runs runs/steps1800
    python scripts/seed_study.py table --seeds 0 1 2 --runs runs/steps1800 --out runs/steps1800

Run it with nothing else on the CPU: the stages use every core.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from rnr.evaluation.seed_study import (
    check_same_overrides,
    lane_dir,
    markdown,
    params_seed,
    parse_override,
    prepare_lane,
    read_results,
    run_lane,
    run_script,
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
    ap.add_argument("--set", dest="overrides", nargs="+", default=[], metavar="KEY=VALUE",
                    help="run: params of every lane (e.g. train_autoencoder.steps=1800); then every seed, "
                         "params.yaml's included, runs in a lane; use its own --runs")
    ap.add_argument("--out", type=Path, default=REPO / "reports", help="table: where seed_study.json and "
                                                                         "tables/recon_seeds.md go")
    args = ap.parse_args(argv)
    own = params_seed(REPO)
    overrides = dict(parse_override(text) for text in args.overrides)
    if args.command == "run":
        for seed in args.seeds:
            if seed == own and not overrides:
                print(f"seed {seed} is params.yaml's: `dvc repro recon_report` runs it in the repository", flush=True)
                continue
            lane = prepare_lane(REPO, lane_dir(args.runs, seed), seed, overrides)
            run_lane(lane, args.variants, sys.executable)
        return 0
    # a seed's lane if it has one, else the repository itself for params.yaml's seed
    roots = {s: (REPO if s == own and not lane_dir(args.runs, s).is_dir() else lane_dir(args.runs, s))
             for s in args.seeds}
    summary = summarise(read_results(roots, args.variants))
    summary["overrides"] = check_same_overrides(roots)
    summary["roots"] = {str(s): os.path.relpath(r, REPO) for s, r in roots.items()}
    text = markdown(summary)
    atomic_write_json(args.out / "seed_study.json", summary)
    atomic_write_text(args.out / "tables" / "recon_seeds.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    run_script(main, "seed_study")
