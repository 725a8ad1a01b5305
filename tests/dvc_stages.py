"""The stages of a ``dvc.yaml`` as DVC expands them (``matrix:``, ``foreach:``, ``${...}``), for the tests that
hold dvc.yaml to the code (tests/test_dvc_deps.py) and that run a stage as DVC would (tests/reliability)."""

from __future__ import annotations

import itertools
import os
import re
import shlex
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from tests.import_closure import REPO

PLACEHOLDER = re.compile(r"\$\{\s*([^}]+?)\s*\}")
PYTHON = re.compile(r"(.*/)?python(\d+(\.\d+)?)?$")


@dataclass
class Stage:
    name: str
    """As DVC names it: ``eval_recon@true-false`` for an expansion."""
    group: str
    """The name in ``dvc.yaml`` (``eval_recon``)."""
    cmds: list[str]
    deps: list[str]
    wdir: Path
    """The stage's working directory, absolute."""
    outs: list[str] = field(default_factory=list)
    """Its ``outs``, ``metrics`` and ``plots`` paths."""
    params_files: list[str] = field(default_factory=list)
    """The params files its ``params`` read (``params.yaml`` for plain keys)."""


def render(value: object) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


def lookup(context: dict, dotted: str) -> object:
    value: object = context
    for part in dotted.split("."):
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        else:
            raise KeyError(dotted)
    return value


def interpolate(value: object, context: dict) -> object:
    """``${a.b}`` filled in strings (a whole-string placeholder keeps the value's type); unknown ones kept."""
    if isinstance(value, str):
        whole = PLACEHOLDER.fullmatch(value)
        if whole:
            try:
                return lookup(context, whole.group(1))
            except KeyError:
                return value

        def one(match: re.Match) -> str:
            try:
                return render(lookup(context, match.group(1)))
            except KeyError:
                return match.group(0)

        return PLACEHOLDER.sub(one, value)
    if isinstance(value, list):
        return [interpolate(v, context) for v in value]
    if isinstance(value, dict):
        return {k: interpolate(v, context) for k, v in value.items()}
    return value


def load_vars(folder: Path, entries: list) -> dict:
    """DVC's default ``params.yaml`` of ``folder`` then each ``vars`` entry (a dict, or ``file[:key,...]``)."""
    context: dict = {}
    default = folder / "params.yaml"
    if default.is_file():
        context.update(yaml.safe_load(default.read_text()) or {})
    for entry in entries or []:
        if isinstance(entry, dict):
            context.update(entry)
            continue
        name, _, keys = str(entry).partition(":")
        path = folder / name
        if path.is_file():
            data = yaml.safe_load(path.read_text()) or {}
            context.update({k: data[k] for k in keys.split(",") if k in data} if keys else data)
    return context


def expand(dvc_file: Path) -> Iterator[Stage]:
    """The stages of ``dvc_file``, ``matrix:`` and ``foreach:`` ones expanded."""
    folder = dvc_file.parent
    spec = yaml.safe_load(dvc_file.read_text()) or {}
    file_vars = load_vars(folder, spec.get("vars", []))
    for group, body in (spec.get("stages") or {}).items():
        base = {**file_vars, **load_vars(folder, body.get("vars", []))} if "vars" in body else file_vars
        if "foreach" in body:
            items = interpolate(body["foreach"], base)
            template = body["do"]
            if isinstance(items, dict):
                instances = [(f"{group}@{key}", {"key": key, "item": item}) for key, item in items.items()]
            elif isinstance(items, list):
                instances = [(f"{group}@{render(item) if not isinstance(item, (dict, list)) else i}",
                              {"key": i, "item": item}) for i, item in enumerate(items)]
            else:
                raise AssertionError(f"{dvc_file}: stage {group}: cannot expand foreach: {items!r}")
        elif "matrix" in body:
            matrix = {k: interpolate(v, base) for k, v in body["matrix"].items()}
            template = {k: v for k, v in body.items() if k != "matrix"}
            instances = [(f"{group}@{'-'.join(render(v) for v in combo)}",
                          {"item": dict(zip(matrix, combo, strict=True))})
                         for combo in itertools.product(*matrix.values())]
        else:
            template, instances = body, [(group, {})]
        for name, extra in instances:
            stage = interpolate(template, {**base, **extra})
            cmds = stage.get("cmd", [])
            deps = [d if isinstance(d, str) else next(iter(d)) for d in stage.get("deps", []) or []]
            wdir = Path(os.path.normpath(folder / str(stage.get("wdir", "."))))
            outs = [interpolate(o if isinstance(o, str) else next(iter(o)), {**base, **extra})
                    for key in ("outs", "metrics", "plots") for o in stage.get(key, []) or []]
            params = stage.get("params", []) or []
            params_files = sorted({f for p in params if isinstance(p, dict) for f in p}
                                  | ({"params.yaml"} if any(isinstance(p, str) for p in params) else set()))
            yield Stage(name, group, [cmds] if isinstance(cmds, str) else list(cmds), deps, wdir, outs, params_files)


def python_entries(cmd: str) -> Iterator[tuple[str, str]]:
    """``("-m", module)`` or ``("file", path)`` for each ``python ...`` in a command line."""
    tokens = shlex.split(cmd, comments=True)
    for i, token in enumerate(tokens):
        if not PYTHON.fullmatch(token):
            continue
        rest = iter(tokens[i + 1:])
        for arg in rest:
            if arg == "-m":
                yield "-m", next(rest, "")
                break
            if arg in ("-X", "-W", "-c"):
                if arg == "-c":
                    break
                next(rest, None)
            elif not arg.startswith("-"):
                yield "file", arg
                break


def module_file(module: str, wdir: Path) -> Path | None:
    """The file ``python -m module`` runs from ``wdir`` (the cwd first, then the repository root)."""
    for base in dict.fromkeys([wdir, REPO]):
        path = base.joinpath(*module.split("."))
        if (path / "__main__.py").is_file():
            return path / "__main__.py"
        if path.with_suffix(".py").is_file():
            return path.with_suffix(".py")
    return None


def repo_relative(path: Path) -> str:
    path = Path(os.path.normpath(path))
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)


def covered(file: str, deps: list[Path]) -> bool:
    path = REPO / file
    return any(path == dep or path.is_relative_to(dep) for dep in deps)
