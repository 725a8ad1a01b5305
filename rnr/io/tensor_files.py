"""Tensor files (models, localizer nets, checkpoints): a content hash written with them, and one reader.

:func:`with_integrity` adds an ``integrity`` entry (sha256 of every tensor's bytes and of the other fields)
before ``torch.save``; :func:`read_tensor_file` loads with ``weights_only=True`` (no code runs on load) and
:func:`check_integrity` refuses a file whose content does not match that entry or that holds a non-finite
tensor.  Every refusal is a :class:`~rnr.errors.DataError` naming the file (and the tensor).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from rnr.errors import DataError

INTEGRITY_KEY = "integrity"
"""The entry :func:`with_integrity` adds to a tensor file's top-level dictionary."""


def _torch() -> Any:
    import torch  # only tensor files need it: this module stays light for everything else

    return torch


def _is_tensor(value: Any) -> bool:
    return isinstance(value, _torch().Tensor)


def _tensor_sha256(tensor: Any) -> str:
    """sha256 of a tensor's dtype, shape and element bytes (C order, whatever its strides or device)."""
    flat = tensor.detach().cpu().contiguous().reshape(-1)
    h = hashlib.sha256(f"{flat.dtype}|{tuple(tensor.shape)}|".encode())
    h.update(flat.view(_torch().uint8).numpy())
    return h.hexdigest()


def _canonical(value: Any, tensors: dict[str, Any], where: str) -> str:
    """A canonical text of ``value`` with its tensors left out (collected in ``tensors`` by their path, keys
    joined with ``/``): dictionaries in sorted key order, floats exactly (``float.hex``)."""
    if _is_tensor(value):
        tensors[where] = value
        return "T"
    if isinstance(value, dict):
        items = sorted(value.items(), key=lambda kv: (type(kv[0]).__name__, str(kv[0])))
        return "{" + ",".join(f"{_canonical(k, tensors, where)}:{_canonical(v, tensors, f'{where}/{k}'.lstrip('/'))}"
                              for k, v in items) + "}"
    if isinstance(value, (list, tuple)):
        inner = ",".join(_canonical(v, tensors, f"{where}/{i}".lstrip("/")) for i, v in enumerate(value))
        return ("[" + inner + "]") if isinstance(value, list) else ("(" + inner + ")")
    if value is None or isinstance(value, bool):
        return repr(value)
    if isinstance(value, int):
        return str(int(value))
    if isinstance(value, float):
        return float(value).hex()
    if isinstance(value, str):
        return json.dumps(str(value))
    return f"{type(value).__name__}:{value!r}"


def _content(blob: dict[str, Any], unhashed: tuple[str, ...]) -> tuple[str, dict[str, Any]]:
    """(canonical text of the non-tensor fields, tensors by path) of ``blob`` without its ``integrity`` entry
    and its ``unhashed`` keys."""
    tensors: dict[str, Any] = {}
    skip = {INTEGRITY_KEY, *unhashed}
    return _canonical({k: v for k, v in blob.items() if k not in skip}, tensors, ""), tensors


def content_digests(blob: dict[str, Any], unhashed: tuple[str, ...] = ()) -> dict[str, Any]:
    """The ``integrity`` entry of ``blob``: ``{"algorithm": "sha256", "tensors": {path: sha256 of that tensor's
    dtype, shape and bytes}, "fields": sha256 of every other field}``, paths being keys joined by ``/``
    (``state/encoder.head.weight``), in sorted order.  ``unhashed`` keys are left out: a file's configuration
    header, which its loader compares with the configuration it expects anyway.  Deterministic: the same
    content gives the same digests, so a file's bytes stay a function of its weights."""
    text, tensors = _content(blob, unhashed)
    return {"algorithm": "sha256", "tensors": {k: _tensor_sha256(tensors[k]) for k in sorted(tensors)},
            "fields": hashlib.sha256(text.encode()).hexdigest()}


def with_integrity(blob: dict[str, Any], unhashed: tuple[str, ...] = ()) -> dict[str, Any]:
    """``blob`` plus its :func:`content_digests` under ``integrity`` (what a model or checkpoint file holds)."""
    return {**{k: v for k, v in blob.items() if k != INTEGRITY_KEY}, INTEGRITY_KEY: content_digests(blob, unhashed)}


def check_integrity(path: Path | str, blob: Any, unhashed: tuple[str, ...] = ()) -> None:
    """Refuse (:class:`~rnr.errors.DataError`, naming ``path`` and the tensor) a loaded tensor file whose
    content does not match its ``integrity`` entry (made with the same ``unhashed``), or that holds a NaN or
    infinite value in any tensor.

    A file written before files carried a hash (models and checkpoints in users' DVC caches) has no
    ``integrity`` entry: it is accepted on the finiteness check alone."""
    torch = _torch()
    if not isinstance(blob, dict):
        raise DataError(f"{path}: not a tensor file of this project (a {type(blob).__name__}, not a mapping)")
    stored = blob.get(INTEGRITY_KEY)
    text, tensors = _content(blob, unhashed)
    if stored is not None:
        if (not isinstance(stored, dict) or stored.get("algorithm") != "sha256"
                or not isinstance(stored.get("tensors"), dict)):
            raise DataError(f"{path}: its integrity entry is damaged (the file is corrupt)")
        odd = sorted(set(stored["tensors"]) ^ set(tensors))
        if odd:
            raise DataError(f"{path}: tensor {odd[0]} is missing or extra against its stored hashes "
                            "(the file is corrupt)")
        for key in sorted(tensors):
            if _tensor_sha256(tensors[key]) != stored["tensors"][key]:
                raise DataError(f"{path}: tensor {key} does not match its stored sha256 (the file is corrupt)")
        if hashlib.sha256(text.encode()).hexdigest() != stored.get("fields"):
            raise DataError(f"{path}: its fields other than tensors do not match their stored sha256 "
                            "(the file is corrupt)")
    for key in sorted(tensors):
        t = tensors[key]
        if (t.is_floating_point() or t.is_complex()) and not bool(torch.isfinite(t).all()):
            bad = int((~torch.isfinite(t)).sum())
            raise DataError(f"{path}: tensor {key} holds {bad} non-finite value{'s' if bad > 1 else ''} "
                            f"(NaN or inf) of {t.numel()}")


def read_tensor_file(path: Path | str, what: str, made_by: str) -> Any:
    """``torch.load(path, weights_only=True)`` on the CPU; a missing file is a DataError saying which stage
    (``made_by``) writes it, an unreadable one a DataError naming ``what`` it should have been."""
    try:
        return _torch().load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise DataError(f"{path}: no such {what} (run {made_by})") from None
    except Exception as err:  # unpickling errors come in many types
        raise DataError(f"{path}: not a readable {what} ({err})") from None
