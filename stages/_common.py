"""What every stage script shares: its command line (``--help`` prints the usage and runs nothing), strict
params, and known errors turned into one clear line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rnr.config import ConfigError, load_params
from rnr.errors import DataError

EPILOG = ("A DVC stage: run it with `dvc repro <stage>` (see dvc.yaml); it reads params.yaml in the working "
          "directory and writes the outputs dvc.yaml lists.")


def flag(text: str) -> bool:
    """``true`` / ``false`` as DVC renders a boolean matrix value in ``cmd``."""
    value = text.strip().lower()
    if value not in ("true", "false"):
        raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")
    return value == "true"


VARIANT_ARGUMENTS = (("weight", {"type": flag, "help": "weighted map (eq. 6): true | false"}),
                     ("pe", {"type": flag, "help": "positional encoding (eq. 5): true | false"}))
"""The positional arguments of a Weight x PE matrix stage (``python -m stages.build_maps true false``)."""


def paths(*names: str) -> tuple[tuple[str, dict[str, Any]], ...]:
    """Required path options ``--<name>`` (``-`` for ``_``), one per input or output of the stage: dvc.yaml's
    ``cmd`` names them, so the script repeats none of dvc.yaml's paths (``main`` gets them as ``<name>``)."""
    return tuple((f"--{n.replace('_', '-')}", {"type": Path, "required": True, "metavar": "PATH", "dest": n})
                 for n in names)


def stage_parser(name: str, doc: str | None, arguments: Sequence[tuple[str, dict[str, Any]]] = ()
                 ) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=f"python -m stages.{name}", description=doc, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    for arg, kwargs in arguments:
        parser.add_argument(arg, **kwargs)
    return parser


def run_stage(name: str, body: Callable[..., str], doc: str | None = None,
              arguments: Sequence[tuple[str, dict[str, Any]]] = (), argv: Sequence[str] | None = None) -> None:
    """Parse the command line (``--help``: usage, then exit before anything runs), then run
    ``body(params, **arguments)``; print its one-line summary, or the error that stopped it, and exit."""
    args = stage_parser(name, doc, arguments).parse_args(argv)
    try:
        cfg = load_params()
        summary = body(cfg, **vars(args))
    except (ConfigError, DataError) as err:
        print(f"{name}: error: {err}", file=sys.stderr)
        sys.exit(2)
    print(f"{name}: {summary}")
