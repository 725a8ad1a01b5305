"""Reading and checking the stages' metrics files for the report (errors name the file and key).

Every check raises :class:`rnr.errors.DataError` with the file, the dotted key and, for a
missing file, the DVC stage that writes it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from rnr.errors import DataError


def read_json(path: Path | str, stage: str) -> Any:
    """The parsed JSON of ``path``; a missing file names ``stage``, the stage that writes it."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path} is missing: it is written by the `{stage}` stage "
                        f"(run `dvc repro {stage}`, or the stages before it)")
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DataError(f"{path} (written by the `{stage}` stage) is not readable JSON: {err}") from err


def section(data: Any, key: str, path: Path | str) -> dict[str, Any]:
    """``data[key]`` when ``data`` is keyed by the section name, else ``data`` itself (bare form)."""
    if not isinstance(data, dict):
        raise DataError(f"{path}: expected a JSON object at the top level, got {type(data).__name__}")
    inner = data.get(key, data)
    if not isinstance(inner, dict):
        raise DataError(f"{path}: `{key}` must be an object, got {type(inner).__name__}")
    return inner


def mapping(data: dict[str, Any], key: str, path: Path | str, where: str) -> dict[str, Any]:
    """The object ``data[key]``; ``where`` is the dotted key of ``data`` for the message."""
    if key not in data:
        raise DataError(f"{path}: missing key `{where}.{key}`")
    value = data[key]
    if not isinstance(value, dict):
        raise DataError(f"{path}: `{where}.{key}` must be an object, got {type(value).__name__}")
    return value


def number(data: dict[str, Any], key: str, path: Path | str, where: str, *, nullable: bool = False,
           lo: float | None = None, hi: float | None = None) -> float | None:
    """The finite number ``data[key]`` (``None`` allowed when ``nullable``), optionally in [lo, hi]."""
    if key not in data:
        raise DataError(f"{path}: missing key `{where}.{key}`")
    value = data[key]
    if value is None and nullable:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DataError(f"{path}: `{where}.{key}` must be a finite number, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise DataError(f"{path}: `{where}.{key}` = {value!r} is outside [{lo}, {hi}]")
    return value


def numeric_extras(data: dict[str, Any], skip: set[str]) -> dict[str, Any]:
    """The entries of ``data`` outside ``skip`` that DVC can show: finite numbers and nested such objects."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        if key in skip:
            continue
        if isinstance(value, bool):
            out[key] = value
        elif isinstance(value, (int, float)) and math.isfinite(value):
            out[key] = value
        elif isinstance(value, dict):
            inner = numeric_extras(value, set())
            if inner:
                out[key] = inner
    return out


def fmt(value: float | None, digits: int, scale: float = 1.0) -> str:
    """``value * scale`` with ``digits`` decimals, or ``n/a``."""
    return "n/a" if value is None else f"{value * scale:.{digits}f}"


def hz(ms: float | None) -> float | None:
    """Rate in Hz of a per-frame time in milliseconds."""
    return None if ms is None or ms <= 0 else 1000.0 / ms
