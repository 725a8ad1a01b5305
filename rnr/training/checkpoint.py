"""Checkpoints that resume a killed run exactly.

A checkpoint holds the step, the model and optimiser state, the loss history and the
configuration it was made under; it is written atomically and read with
``torch.load(weights_only=True)`` (no code can run on load).  Randomness is derived from
``(seed, step)`` (:func:`step_rng`), so a resumed run draws exactly what the uninterrupted run
would have drawn, with no generator state to save.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rnr.config import ConfigError, differing_keys, section_from_dict, to_dict
from rnr.errors import DataError
from rnr.io.atomic import atomic_write_bytes


def step_rng(seed: int, step: int, stream: int = 0) -> tuple[np.random.Generator, torch.Generator]:
    """Independent numpy and torch generators for one training step."""
    state = np.random.SeedSequence([seed, stream, step]).generate_state(2)
    gen = torch.Generator().manual_seed(int(state[1]))
    return np.random.default_rng(int(state[0])), gen


def save_checkpoint(path: Path | str, step: int, modules: dict[str, torch.nn.Module],
                    optimizer: torch.optim.Optimizer, history: list[dict[str, float]], config: dict[str, Any]) -> None:
    """Write a checkpoint atomically (temp file, then rename)."""
    blob = {
        "step": int(step),
        "modules": {name: m.state_dict() for name, m in modules.items()},
        "optimizer": optimizer.state_dict(),
        "history": history,
        "config": config,
    }
    buf = io.BytesIO()
    torch.save(blob, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: Path | str, config: dict[str, Any],
                    sections: dict[str, type] | None = None) -> dict[str, Any]:
    """Read a checkpoint safely; one made under another configuration is refused, naming the keys.

    ``sections`` maps keys of ``config`` to their config classes (``{"model": ModelConfig}``): the saved
    value of each is read through :func:`rnr.config.section_from_dict` before the comparison, so a
    checkpoint saved before a key existed resumes when the key is at its default (what that run used),
    and an unknown saved key is a clear refusal."""
    path = Path(path)
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # unpickling errors come in many types
        raise DataError(f"{path}: not a readable checkpoint ({err})") from None
    if not isinstance(blob, dict) or "step" not in blob:
        raise DataError(f"{path}: not a checkpoint of this project")
    saved = normalised_sections(path, blob.get("config") or {}, sections or {})
    if saved != config:
        keys = differing_keys(saved, config)
        raise DataError(f"{path}: made with a different configuration (differs in: {', '.join(keys)})")
    return blob


def normalised_sections(path: Path, saved: dict[str, Any], sections: dict[str, type]) -> dict[str, Any]:
    """``saved`` with each key of ``sections`` rebuilt from its class: missing keys at their defaults."""
    out = dict(saved)
    for key, cls in sections.items():
        if isinstance(out.get(key), dict):
            try:
                out[key] = to_dict(section_from_dict(cls, out[key], key))
            except ConfigError as err:
                raise DataError(f"{path}: made with a configuration this version cannot read ({err})") from None
    return out


def restore(blob: dict[str, Any], modules: dict[str, torch.nn.Module], optimizer: torch.optim.Optimizer) -> None:
    """Load module and optimiser state from a checkpoint dictionary."""
    for name, module in modules.items():
        module.load_state_dict(blob["modules"][name])
    optimizer.load_state_dict(blob["optimizer"])
