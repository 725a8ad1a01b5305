"""``python -m rnr.config {apply,check,show}``: merge an overlay, validate, list the keys."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from rnr.config.fields import ConfigError
from rnr.config.loader import PARAMS_FILE, apply_overlay, describe, load_params


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rnr.config", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_apply = sub.add_parser("apply", help="deep-merge a partial overlay into params.yaml")
    p_apply.add_argument("overlay", type=Path)
    p_apply.add_argument("--params", type=Path, default=PARAMS_FILE)
    p_check = sub.add_parser("check", help="validate a params file")
    p_check.add_argument("--params", type=Path, default=PARAMS_FILE)
    p_show = sub.add_parser("show", help="list every key of a params file (its value there) with its doc")
    p_show.add_argument("--params", type=Path, default=PARAMS_FILE)
    p_show.add_argument("--defaults", action="store_true", help="list the code's defaults instead of the file's values")
    args = parser.parse_args(argv)
    try:
        if args.command == "apply":
            apply_overlay(args.overlay, args.params)
            print(f"merged {args.overlay} into {args.params}")
        elif args.command == "check":
            load_params(args.params)
            print(f"{args.params}: ok")
        else:
            print("\n".join(describe(None if args.defaults else load_params(args.params))))
            sys.stdout.flush()
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `... show | head`: the reader has gone, not an error
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (no flush of the closed pipe at exit)
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
