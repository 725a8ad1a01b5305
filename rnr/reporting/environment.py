"""What was run: the profile and the params that differ from the defaults, the data, the software and machine."""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

from rnr.config import Config, ConfigError, deep_merge, from_dict, to_dict
from rnr.errors import DataError

PACKAGES = ("torch", "numpy", "scipy", "scikit-image", "opencv-python-headless", "matplotlib", "pandas", "dvc",
            "ruamel.yaml", "rosbags", "lpips")


@dataclass
class Profile:
    """The overlay profile params.yaml matches best, and the keys where it departs from that profile."""

    name: str  # "default" (the dataclass defaults) or an overlay's stem ("smoke", "paper")
    overrides: list[tuple[str, Any, Any]] = field(default_factory=list)  # (dotted key, profile value, value)

    @property
    def label(self) -> str:
        if not self.overrides:
            return self.name
        keys = ", ".join(k for k, _, _ in self.overrides)
        return f"{self.name} + {len(self.overrides)} override(s): {keys}"


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Dotted keys of a nested mapping (lists are leaves)."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        dotted = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict):
            out.update(flatten(value, dotted))
        else:
            out[dotted] = value
    return out


def param_diffs(params: dict[str, Any], base: dict[str, Any] | None = None) -> list[tuple[str, Any, Any]]:
    """``(dotted key, base value, value)`` for every leaf of ``params`` unlike ``base`` (default: ``Config()``)."""
    flat = flatten(params)
    ref = flatten(base if base is not None else to_dict(Config()))
    return [(k, ref.get(k), v) for k, v in flat.items() if ref.get(k) != v]


def load_overlays(configs_dir: Path | str) -> dict[str, dict[str, Any]]:
    """``{stem: overlay}`` of every ``configs/*.yaml``."""
    out = {}
    for path in sorted(Path(configs_dir).glob("*.yaml")):
        try:
            overlay = yaml.safe_load(path.read_text()) or {}
        except (OSError, yaml.YAMLError) as err:
            raise DataError(f"{path}: cannot read the profile overlay: {err}") from err
        if not isinstance(overlay, dict):
            raise DataError(f"{path}: a profile overlay must be a mapping")
        out[path.stem] = overlay
    return out


def detect_profile(params: dict[str, Any], overlays: dict[str, dict[str, Any]]) -> Profile:
    """The profile (defaults, or defaults + one overlay) that ``params`` (a full ``to_dict(cfg)``) is closest to."""
    defaults = to_dict(Config())
    candidates = {"default": defaults}
    for name, overlay in overlays.items():
        try:
            candidates[name] = to_dict(from_dict(deep_merge(defaults, overlay)))
        except ConfigError:
            continue  # an overlay that does not validate is no profile this run can be in
    scored = [(len(param_diffs(params, base)), i, name) for i, (name, base) in enumerate(candidates.items())]
    _, _, best = min(scored)
    return Profile(best, param_diffs(params, candidates[best]))


def data_summary(manifest: Any, path: Path | str) -> dict[str, dict[str, Any]]:
    """Per split: source, scene count and names, frames kept, frames dropped by reason (from the manifest)."""
    splits = manifest.get("splits") if isinstance(manifest, dict) else None
    if not isinstance(splits, dict):
        raise DataError(f"{path}: missing key `splits`")
    out = {}
    for name, split in splits.items():
        scenes = split.get("scenes") if isinstance(split, dict) else None
        if not isinstance(scenes, list):
            raise DataError(f"{path}: `splits.{name}.scenes` must be a list")
        dropped: dict[str, int] = {}
        for i, scene in enumerate(scenes):
            if not isinstance(scene, dict) or not isinstance(scene.get("frames"), list):
                raise DataError(f"{path}: `splits.{name}.scenes[{i}].frames` must be a list")
            for reason, frames in (scene.get("dropped") or {}).items():
                dropped[reason] = dropped.get(reason, 0) + (len(frames) if isinstance(frames, list) else int(frames))
        out[name] = {"source": split.get("source", "?"), "scenes": len(scenes),
                     "names": [s.get("name", "?") for s in scenes],
                     "frames_kept": sum(len(s["frames"]) for s in scenes), "frames_dropped": dropped}
    return out


def package_versions(names: tuple[str, ...] = PACKAGES) -> dict[str, str]:
    """Installed version of each distribution ('not installed' when absent), and Python's."""
    out = {"python": platform.python_version()}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else ``platform.processor()``)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def machine() -> dict[str, Any]:
    """CPU model, logical cores (all and usable by this process), torch threads and the GPU if any."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    info: dict[str, Any] = {"os": f"{platform.system()} {platform.release()}", "cpu": cpu_model(),
                            "cores": os.cpu_count(), "cores_usable": usable, "gpu": "none"}
    try:
        import torch

        info["torch_threads"] = torch.get_num_threads()
        if torch.cuda.is_available():
            info["gpu"] = ", ".join(torch.cuda.get_device_name(i) for i in range(torch.cuda.device_count()))
    except ImportError:
        pass
    return info
