"""The building blocks of every section: :class:`ConfigError`, :func:`param` (a field with a one-line doc and
bounds) and :func:`section` (a nested section)."""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import field
from typing import Any


class ConfigError(ValueError):
    """A parameter file is invalid; the message names the file and the dotted key."""


def param(default: Any, doc: str, *, ge: float | None = None, gt: float | None = None,
          le: float | None = None, lt: float | None = None) -> Any:
    """A dataclass field with a one-line ``doc`` and optional numeric bounds."""
    meta = {"doc": doc, "ge": ge, "gt": gt, "le": le, "lt": lt}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    if dataclasses.is_dataclass(default):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return field(default=default, metadata=meta)


def section(cls: type, doc: str) -> Any:
    """A nested section field whose default is ``cls()``."""
    return field(default_factory=cls, metadata={"doc": doc})
