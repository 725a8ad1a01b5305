"""The compute device named by the top-level ``device`` parameter (``auto`` | ``cpu`` | ``cuda``)."""

from __future__ import annotations

import torch

DEVICE_NAMES = ("auto", "cpu", "cuda")


def resolve_device(name: str) -> torch.device:
    """``auto``: the first CUDA GPU when one is usable, else the CPU; ``cpu``; ``cuda`` (``cuda:N`` too).

    ValueError for any other name, or when a CUDA device is asked for and this torch build or
    machine has none (the message says which, and how to fall back).
    """
    key = str(name).strip().lower()
    if key == "auto":
        return torch.device("cuda") if torch.cuda.is_available() else torch.device("cpu")
    if key == "cpu":
        return torch.device("cpu")
    if key == "cuda" or key.startswith("cuda:"):
        if not torch.cuda.is_available():
            why = ("this torch build has no CUDA support" if torch.version.cuda is None
                   else "no CUDA GPU is visible (driver, CUDA_VISIBLE_DEVICES)")
            raise ValueError(f"device {name!r} was asked for but {why} (torch {torch.__version__}); "
                             "set device: auto or device: cpu in params.yaml")
        dev = torch.device(key)
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise ValueError(f"device {name!r}: only {torch.cuda.device_count()} CUDA device(s) are visible")
        return dev
    raise ValueError(f"unknown device {name!r}: expected one of {', '.join(DEVICE_NAMES)} (or cuda:N)")


def describe_device(device: torch.device) -> str:
    """A one-line name of ``device``: the GPU's name for CUDA, ``cpu`` otherwise."""
    if device.type == "cuda":
        return f"cuda ({torch.cuda.get_device_name(device)})"
    return "cpu"
