"""What every stage script shares: load params strictly, turn known errors into one clear line."""

from __future__ import annotations

import sys
from collections.abc import Callable

from rnr.config import Config, ConfigError, load_params
from rnr.errors import DataError


def run_stage(name: str, body: Callable[[Config], str]) -> None:
    """Run ``body(params)``; print its one-line summary, or the error that stopped it, and exit."""
    try:
        cfg = load_params()
        summary = body(cfg)
    except (ConfigError, DataError) as err:
        print(f"{name}: error: {err}", file=sys.stderr)
        sys.exit(2)
    print(f"{name}: {summary}")
