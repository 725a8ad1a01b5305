"""The real RGB-D test scenes of ``data.real`` (ScanNet's layout), read and resized as the training and test
scenes are: frames checked as ``prepare_data`` checks them, resized as ``resize`` resizes them, with the world's up
axis estimated (``up: auto``: real worlds are rarely z-up, the HoloLens fixture's is y-up).

A real scene is a test scene only: :func:`refuse_training_scenes` stops a run whose training split holds it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rnr.config import Config, ConfigError, RealSceneConfig
from rnr.data.prepare import scene_entry
from rnr.data.resize import resized_scene
from rnr.data.scannet import open_scene
from rnr.data.store import SceneFrames
from rnr.errors import DataError


def scene_folder(real: RealSceneConfig) -> Path:
    """``<root>/<scene>``: the folder ``eval_real`` reads (its DVC dependency)."""
    return Path(real.root) / real.scene


def find_real_scene(cfg: Config, name: str) -> RealSceneConfig:
    """The ``data.real`` entry of scene ``name`` (a ConfigError names the scenes listed when it is not one)."""
    for real in cfg.data.real:
        if real.scene == name:
            return real
    raise ConfigError(f"{name!r} is not a scene of data.real ({', '.join(r.scene for r in cfg.data.real)})")


def refuse_training_scenes(cfg: Config, manifest: dict[str, Any]) -> None:
    """DataError naming every ``data.real`` scene that the prepared training split (``manifest``, as
    ``prepare_data`` wrote it, a drawn ScanNet count included) holds: a real scene is never trained on."""
    train = manifest.get("splits", {}).get("train", {})
    trained = {entry["name"] for entry in train.get("scenes", [])
               if entry.get("source", train.get("source")) == "scannet"}
    clash = [real.scene for real in cfg.data.real if real.scene in trained]
    if clash:
        raise DataError(f"data.real: {', '.join(clash)} is among the training scenes (data.train, "
                        f"data/prepared/manifest.json); a real scene is a test scene only, never train on it")


def load_real_scene(real: RealSceneConfig, cfg: Config) -> SceneFrames:
    """Scene ``real`` resized in memory (:func:`rnr.data.resize.resized_scene`) after the frame checks of
    ``prepare_data`` (``eval_real.max_frames`` evenly strided frames at most; ``data.skip_bad_frames``): rgb
    [N, H, W, 3], depth [N, H, W] mm, poses [N, 4, 4] z-up; ``info`` adds the frames dropped by reason.

    Any problem (no valid frame, e.g. every depth image empty; gravity or floor not found; a corrupt file) is a
    DataError naming the scene."""
    root = Path(real.root)
    try:
        entry = scene_entry(open_scene(root, real.scene), root, cfg.eval_real.max_frames, cfg.data.skip_bad_frames)
        scene = resized_scene(entry, real.up, cfg.resize)
    except DataError as err:
        raise DataError(f"data.real scene {real.scene} ({scene_folder(real)}): {err}") from None
    scene.info.update(source_frames=entry["num_frames"], dropped={k: len(v) for k, v in entry["dropped"].items()})
    return scene
