"""``python -m rnr.bench [--quick] [--threads N] [--device D] [--json PATH]``: run the benchmark, print the medians.

Sizes come from ``params.yaml`` (``--params`` for another file); ``--quick`` keeps two points per
scaling curve and times slow calls once (about a minute on two cores).  The DVC stage ``bench``
(``stages/bench.py``) runs the same and writes ``reports/bench.json``, the table and the figures.
"""

from __future__ import annotations

import argparse
import sys

import torch

from rnr.bench.suite import markdown_table, quick_config, run_bench
from rnr.config import ConfigError, load_params
from rnr.io.atomic import atomic_write_json


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rnr.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two points per curve, slow calls timed once")
    parser.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    parser.add_argument("--device", choices=("auto", "cpu", "cuda"), help="override the params' device")
    parser.add_argument("--threads", type=int,
                        help="torch.set_num_threads before timing (default: bench.threads; 0 = torch's)")
    parser.add_argument("--json", help="also write the whole report as JSON here")
    args = parser.parse_args(argv)
    try:
        cfg = load_params(args.params)
    except ConfigError as err:
        print(f"rnr.bench: error: {err}", file=sys.stderr)
        return 2
    if args.quick:
        cfg = quick_config(cfg)
    threads = args.threads or cfg.bench.threads
    if threads:
        torch.set_num_threads(threads)
    try:
        report = run_bench(cfg, args.device or cfg.device, log=lambda msg: print(msg, flush=True))
    except ValueError as err:
        print(f"rnr.bench: error: {err}", file=sys.stderr)
        return 2
    print()
    print(markdown_table(report), end="")
    print(f"\n{report['seconds']:.1f} s in all")
    if args.json:
        atomic_write_json(args.json, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
