"""What the studies' stages share.

A study stage runs from the repository root (``wdir: ../..`` in ``studies/<name>/dvc.yaml``) under
:func:`run_study_stage`, so it reads the main ``params.yaml`` strictly, as the main stages do.  It
changes only its study's axis, in memory (:func:`with_changes`: ``train_seed``, ``train_autoencoder.steps``),
takes the axis' values from its own ``studies/<name>/params.yaml`` (:func:`study_params`, or the command line
that DVC's ``matrix`` fills in) and calls the library functions the main stages call.  Its inputs and outputs
are path options in its ``cmd`` (:func:`paths`), as in the main pipeline.  Table I's evaluation
of a trained model is :mod:`studies.evaluate` (kept apart so that a change to it does not re-run trainings).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import yaml

from rnr.config import Config, ConfigError, from_dict, load_params, to_dict
from rnr.errors import DataError
from rnr.model import Variant

PARAMS = Path("params.yaml")
"""The main pipeline's params, which every study stage reads (and declares in its ``params``)."""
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


def variant_arg(text: str) -> Variant:
    """:func:`variant_from_tag` for a command-line argument (argparse reports the error)."""
    try:
        return variant_from_tag(text)
    except ConfigError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def run_study_stage(module: str, body: Callable[..., str], doc: str | None = None,
                    arguments: Sequence[tuple[str, dict[str, Any]]] = (), argv: Sequence[str] | None = None) -> None:
    """Parse the stage script's command line (``python -m <module> ...``; ``--help`` runs nothing), read the main
    ``params.yaml`` strictly, run ``body(params, **arguments)`` and print its one-line summary, or the error
    (bad params or data) that stopped it, and exit 2."""
    parser = argparse.ArgumentParser(prog=f"python -m {module}", description=doc,
                                     epilog="A study's DVC stage: run it with `dvc repro` on its dvc.yaml (from the "
                                            "repository root, see studies/README.md).",
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    for name, kwargs in arguments:
        parser.add_argument(name, **kwargs)
    args = parser.parse_args(argv)
    label = module.removeprefix("studies.")
    try:
        summary = body(load_params(PARAMS), **vars(args))
    except (ConfigError, DataError) as err:
        print(f"{label}: error: {err}", file=sys.stderr)
        sys.exit(2)
    print(f"{label}: {summary}")


def paths(*names: str) -> tuple[tuple[str, dict[str, Any]], ...]:
    """Required path options ``--<name>`` (``-`` for ``_``), one per input or output of the stage: the study's
    ``dvc.yaml`` names them in ``cmd``, as the main pipeline's does, so a script repeats none of its paths."""
    return tuple((f"--{n.replace('_', '-')}", {"type": Path, "required": True, "metavar": "PATH", "dest": n})
                 for n in names)


SEED_AND_VARIANT = (("train_seed", {"type": int, "help": "the training's train_seed"}),
                    ("variant", {"type": variant_arg, "help": f"one of {', '.join(TAGS)}"}))
"""The positional arguments of a stage over (seed, variant)."""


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


def study_file(name: str) -> dict[str, Any]:
    """``studies/<name>/params.yaml``, the study's own settings (a ConfigError if it is not a mapping)."""
    path = STUDIES / name / "params.yaml"
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping, got {type(data).__name__}")
    return data


def study_params(name: str, keys: dict[str, type]) -> dict[str, Any]:
    """The study's own axes from ``studies/<name>/params.yaml``: each of ``keys`` a non-empty list of distinct
    values of its type (a ConfigError otherwise)."""
    data = study_file(name)
    out = {}
    for key, kind in keys.items():
        values = data.get(key)
        if (not isinstance(values, list) or not values or len(set(values)) != len(values)
                or not all(isinstance(v, kind) and not isinstance(v, bool) for v in values)):
            raise ConfigError(f"{STUDIES / name / 'params.yaml'}: {key} must be a non-empty list of distinct "
                              f"{kind.__name__} values, got {values!r}")
        out[key] = values
    return out


def check_real_scene_dirs(cfg: Config, scene_dirs: Sequence[Path], stage: str) -> None:
    """ConfigError unless ``scene_dirs`` are ``data.real``'s scene folders (``<root>/<scene>``) in its order: a study
    stage over the real scenes lists them in its dvc.yaml (``--scene-dir``, once per scene, and as deps), so that its
    deps are what it reads."""
    want = [os.path.normpath(Path(r.root) / r.scene) for r in cfg.data.real]
    if [os.path.normpath(p) for p in scene_dirs] != want:
        raise ConfigError(f"{stage}: --scene-dir {', '.join(map(str, scene_dirs))} are not data.real's folders "
                          f"({', '.join(want)}); list the same in the study's dvc.yaml (cmd and deps)")


SCENE_DIRS = ("--scene-dir", {"type": Path, "action": "append", "required": True, "dest": "scene_dirs",
                              "metavar": "PATH", "help": "a data.real scene folder, once per scene, in its order"})
"""The repeated ``--scene-dir`` option of a study stage over the real scenes (:func:`check_real_scene_dirs`)."""
