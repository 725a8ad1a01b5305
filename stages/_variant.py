"""Parse the Weight x PE variant a matrix stage was called for (``true false`` as DVC renders them)."""

import sys

from rnr.training.autoencoder import Variant


def _flag(text: str, name: str) -> bool:
    value = text.strip().lower()
    if value not in ("true", "false"):
        sys.exit(f"expected {name} to be true or false, got {text!r}")
    return value == "true"


def variant_from_argv(argv: list[str]) -> Variant:
    """``[weight, pe]`` -> :class:`Variant`."""
    if len(argv) != 2:
        sys.exit("usage: python -m stages.<stage> <weight: true|false> <pe: true|false>")
    return Variant(weight=_flag(argv[0], "weight"), pe=_flag(argv[1], "pe"))
