"""What the studies' stages share.

A study stage runs from the repository root (``wdir: ../..`` in ``studies/<name>/dvc.yaml``) under
:func:`stages._common.run_stage`, so it reads the main ``params.yaml`` strictly, as the main stages do.  It
changes only its study's axis, in memory (:func:`with_changes`: ``train_seed``, ``train_autoencoder.steps``),
takes the axis' values from its own ``studies/<name>/params.yaml`` (:func:`study_params`, or the command line
that DVC's ``matrix`` fills in) and calls the library functions the main stages call.  Table I's evaluation
of a trained model is :mod:`studies.evaluate` (kept apart so that a change to it does not re-run trainings).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from rnr.config import Config, ConfigError, from_dict, to_dict
from rnr.model import Variant

RESIZED = Path("data/resized")
"""The main pipeline's ``resize`` output, the data every study reads (a dep of its stages)."""
STUDIES = Path("studies")
TAGS = tuple(Variant(weight, pe).tag for weight in (False, True) for pe in (False, True))
"""``false_false``, ``false_true``, ``true_false``, ``true_true``."""


def variant_from_tag(tag: str) -> Variant:
    """``"true_false"`` -> ``Variant(weight=True, pe=False)``; any other text is a ConfigError."""
    weight, _, pe = tag.partition("_")
    variant = Variant(weight=weight == "true", pe=pe == "true")
    if variant.tag != tag:
        raise ConfigError(f"unknown variant {tag!r}; expected one of {', '.join(TAGS)}")
    return variant


def stage_args(module: str, argv: list[str], kinds: dict[str, Callable[[str], Any]]) -> list[Any]:
    """The command-line arguments of the stage script ``module`` (as its ``dvc.yaml`` fills them in), one per
    entry of ``kinds`` (name -> converter, e.g. ``int`` or :func:`variant_from_tag`); a wrong count or value
    exits with a usage line."""
    usage = f"usage: python -m {module} " + " ".join(f"<{name}>" for name in kinds)
    if len(argv) != len(kinds):
        sys.exit(usage)
    try:
        return [convert(text) for convert, text in zip(kinds.values(), argv, strict=True)]
    except ValueError as err:
        sys.exit(f"{usage}: {err}")


def with_changes(cfg: Config, changes: dict[str, Any]) -> Config:
    """``cfg`` with dotted keys replaced (``{"train_seed": 1}``, ``{"train_autoencoder.steps": 1200}``), checked
    as strictly as ``params.yaml`` is (an unknown key or an out-of-range value is a ConfigError)."""
    for key, value in changes.items():
        cfg = _replace(cfg, key.split("."), value, key)
    return from_dict(to_dict(cfg))


def _replace(node: Any, parts: list[str], value: Any, key: str) -> Any:
    names = {f.name for f in dataclasses.fields(node)} if dataclasses.is_dataclass(node) else set()
    if parts[0] not in names:
        raise ConfigError(f"{key}: no such param")
    if len(parts) == 1:
        if dataclasses.is_dataclass(getattr(node, parts[0])):
            raise ConfigError(f"{key}: a section, not a param")
        return dataclasses.replace(node, **{parts[0]: value})
    return dataclasses.replace(node, **{parts[0]: _replace(getattr(node, parts[0]), parts[1:], value, key)})


def study_params(name: str, keys: dict[str, type]) -> dict[str, Any]:
    """The study's own axes from ``studies/<name>/params.yaml``: each of ``keys`` a non-empty list of distinct
    values of its type (a ConfigError otherwise)."""
    path = STUDIES / name / "params.yaml"
    data = yaml.safe_load(path.read_text()) or {}
    out = {}
    for key, kind in keys.items():
        values = data.get(key)
        if (not isinstance(values, list) or not values or len(set(values)) != len(values)
                or not all(isinstance(v, kind) and not isinstance(v, bool) for v in values)):
            raise ConfigError(f"{path}: {key} must be a non-empty list of distinct {kind.__name__} values, "
                             f"got {values!r}")
        out[key] = values
    return out
