"""Strict loading of ``params.yaml`` and partial overlays into :class:`~rnr.config.root.Config`.

Loading is strict: an unknown key, a wrong type or an out-of-range value is a :class:`ConfigError` that
names the dotted key.  Overlays (``configs/smoke.yaml``, ``configs/paper.yaml``) are *partial* YAML files
deep-merged into ``params.yaml``, so that DVC hashes the parameters the stages really read.
"""

from __future__ import annotations

import copy
import dataclasses
import io
import math
import types
import typing
from pathlib import Path
from typing import Any, Literal

from rnr.config.fields import ConfigError
from rnr.config.root import Config
from rnr.io.atomic import atomic_write_text

PARAMS_FILE = Path("params.yaml")


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _convert(value: Any, tp: Any, key: str) -> Any:
    """Check ``value`` against the annotation ``tp``; return it (ints widened to float)."""
    origin = typing.get_origin(tp)
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices or isinstance(value, bool) != isinstance(choices[0], bool):
            raise ConfigError(f"{key}: {value!r} is not one of {list(choices)}")
        return value
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(tp)
        # a mapping or a list picks its option by shape, so its own errors (an unknown key) name the key
        shaped = [t for t in options if (isinstance(value, dict) and dataclasses.is_dataclass(t))
                  or (isinstance(value, list) and typing.get_origin(t) is list)]
        if len(shaped) == 1:
            return _convert(value, shaped[0], key)
        errors = []
        for option in options:
            try:
                return _convert(value, option, key)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError(f"{key}: {value!r} matches none of {' | '.join(_type_name(t) for t in typing.get_args(tp))}")
    if origin is list:
        if not isinstance(value, list):
            raise ConfigError(f"{key}: expected a list, got {type(value).__name__} {value!r}")
        (item_tp,) = typing.get_args(tp)
        return [_convert(v, item_tp, f"{key}[{i}]") for i, v in enumerate(value)]
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, key)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {type(value).__name__} {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {type(value).__name__} {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{key}: expected a finite number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {type(value).__name__} {value!r}")
        return value
    raise TypeError(f"unsupported annotation {tp!r} for {key}")


def _check_range(value: Any, meta: typing.Mapping[str, Any], key: str) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return
    bounds = (("ge", lambda a, b: a >= b, ">="), ("gt", lambda a, b: a > b, ">"),
              ("le", lambda a, b: a <= b, "<="), ("lt", lambda a, b: a < b, "<"))
    for name, ok, sign in bounds:
        limit = meta.get(name)
        if limit is not None and not ok(value, limit):
            raise ConfigError(f"{key}: {value!r} is out of range (must be {sign} {limit})")


def _build(cls: type, data: Any, prefix: str) -> Any:
    where = prefix or "params"
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        keys = ", ".join(f"{prefix}.{k}" if prefix else str(k) for k in unknown)
        raise ConfigError(f"unknown key(s) {keys}; known keys here: {', '.join(fields)}")
    defaults = cls()
    kwargs = {}
    for name, f in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name not in data:
            kwargs[name] = getattr(defaults, name)
            continue
        tp = hints[name]
        default = getattr(defaults, name)
        if not dataclasses.is_dataclass(tp) and dataclasses.is_dataclass(default) and isinstance(data[name], dict):
            tp = type(default)  # a union whose default is a section (data.train): a mapping merges onto it
        if dataclasses.is_dataclass(tp):
            # a partial section merges onto that section's own defaults
            base = dataclasses.asdict(default)
            if data[name] is None:
                raise ConfigError(f"{key}: the section is empty (null); give its keys, or leave the section out "
                                  f"for all its defaults")
            kwargs[name] = _build(tp, deep_merge(base, data[name], key), key)
            continue
        value = _convert(data[name], tp, key)
        _check_range(value, f.metadata, key)
        kwargs[name] = value
    return cls(**kwargs)


def from_dict(data: dict[str, Any]) -> Config:
    """Build a :class:`Config` strictly from a (possibly partial) mapping."""
    return _build(Config, data, "")


def section_from_dict(cls: type, data: dict[str, Any], prefix: str) -> Any:
    """Build one section (``cls``, e.g. :class:`ModelConfig` at ``prefix`` ``"model"``) strictly from a
    possibly partial mapping: keys it lacks take their defaults, unknown keys are a ConfigError.  Used to
    read a configuration saved before a key existed as what that version ran: the key's default."""
    return _build(cls, data, prefix)


def to_dict(cfg: Any) -> dict[str, Any]:
    """A plain nested mapping of ``cfg`` (what ``params.yaml`` holds)."""
    return dataclasses.asdict(cfg)


def differing_keys(saved: Any, expected: Any, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two nested mappings (``train.lr``, ``model.map.size``)."""
    if not (isinstance(saved, dict) and isinstance(expected, dict)):
        return [] if saved == expected else [prefix or "(the whole configuration)"]
    keys: list[str] = []
    for k in sorted(set(saved) | set(expected), key=str):
        name = f"{prefix}.{k}" if prefix else str(k)
        if k not in saved or k not in expected:
            keys.append(name)
        else:
            keys.extend(differing_keys(saved[k], expected[k], name))
    return keys


def deep_merge(base: dict[str, Any], overlay: dict[str, Any], where: str = "") -> dict[str, Any]:
    """``overlay`` merged into a copy of ``base``; mappings merge, anything else replaces."""
    if not isinstance(overlay, dict):
        raise ConfigError(f"{where or 'overlay'}: expected a mapping, got {type(overlay).__name__}")
    out = copy.deepcopy(base)
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value, f"{where}.{key}" if where else str(key))
        else:
            out[key] = copy.deepcopy(value)
    return out


def _yaml():
    from ruamel.yaml import YAML

    yaml = YAML()  # round-trip: keeps the comments of params.yaml
    yaml.preserve_quotes = True
    yaml.width = 120
    return yaml


def _read_yaml(path: Path) -> Any:
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise ConfigError(f"cannot read {path}: {err.strerror}") from err
    try:
        return _yaml().load(text)
    except Exception as err:  # ruamel raises several parser error types
        raise ConfigError(f"{path} is not valid YAML: {err}") from err


def _plain(node: Any) -> Any:
    """ruamel's commented containers and scalar subclasses as plain dicts, lists, bools, ints, floats and
    strings.  ruamel's ``ScalarInt`` / ``ScalarString`` would otherwise reach checkpoint headers, where
    ``torch.load(weights_only=True)`` refuses them, and a killed run could not resume."""
    if isinstance(node, dict):
        return {str(k): _plain(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_plain(v) for v in node]
    for plain in (bool, int, float, str):  # bool before int: it is an int subclass
        if isinstance(node, plain):
            return plain(node)
    return node


def load_params(path: Path | str = PARAMS_FILE) -> Config:
    """Read and validate a params file; errors name the file and the key."""
    path = Path(path)
    data = _plain(_read_yaml(path))
    try:
        return from_dict(data or {})
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None


def _merge_into(node: Any, overlay: dict[str, Any]) -> None:
    """Merge ``overlay`` into the ruamel mapping ``node`` in place (comments survive)."""
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(node.get(key), dict):
            _merge_into(node[key], value)
        else:
            node[key] = value


def _overlay_and_merge(overlay_path: Path, params_path: Path) -> tuple[dict[str, Any], Any, Config]:
    """(overlay, params document, the validated merged configuration)."""
    overlay = _plain(_read_yaml(overlay_path))
    if not isinstance(overlay, dict):
        raise ConfigError(f"{overlay_path}: expected a mapping at the top level")
    doc = _read_yaml(params_path)
    try:
        cfg = from_dict(deep_merge(_plain(doc) or {}, overlay))
    except ConfigError as err:
        raise ConfigError(f"{overlay_path} merged into {params_path}: {err}") from None
    return overlay, doc, cfg


def params_with_overlay(overlay_path: Path | str, params_path: Path | str = PARAMS_FILE) -> Config:
    """The configuration of ``params_path`` with a partial overlay (a profile) deep-merged, in memory only."""
    return _overlay_and_merge(Path(overlay_path), Path(params_path))[2]


def apply_overlay(overlay_path: Path | str, params_path: Path | str = PARAMS_FILE) -> Config:
    """Deep-merge a partial overlay into ``params_path`` (validated first, written atomically)."""
    overlay_path, params_path = Path(overlay_path), Path(params_path)
    overlay, doc, cfg = _overlay_and_merge(overlay_path, params_path)
    _merge_into(doc, overlay)
    buf = io.StringIO()
    _yaml().dump(doc, buf)
    atomic_write_text(params_path, buf.getvalue())
    return cfg


def describe(obj: Any = None, prefix: str = "") -> list[str]:
    """One line per key of ``obj`` (default: ``Config()``, the code's defaults): dotted name, value and doc."""
    obj = Config() if obj is None else obj
    lines = []
    for f in dataclasses.fields(obj):
        key = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            lines.append(f"{key}:  # {f.metadata.get('doc', '')}")
            lines.extend(describe(value, key))
        elif isinstance(value, list) and value and all(dataclasses.is_dataclass(v) for v in value):
            lines.append(f"{key}:  # {f.metadata.get('doc', '')}")  # a list of sections (data.real): each item's keys
            for i, item in enumerate(value):
                lines.extend(describe(item, f"{key}[{i}]"))
        else:
            lines.append(f"{key} = {value!r}  # {f.metadata.get('doc', '')}")
    return lines
