"""The real RGB-D fixture scene (``../shared/fixtures``: 50 SUN3D frames in ScanNet's export layout, beside the
clone; ``fixture`` in ``studies/real_scene/params.yaml``), resized as the ``resize`` stage resizes (gravity
estimated: SUN3D is not z-up)."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from rnr.config import Config
from rnr.data.prepare import scene_entry
from rnr.data.resize import resize_scene
from rnr.data.scannet import open_scene
from rnr.data.store import SceneFrames, load_scene


def load_real_scene(root: Path, name: str, cfg: Config) -> tuple[SceneFrames, dict[str, Any]]:
    """Scene ``name`` of a ScanNet-layout folder ``root`` (export or ``.sens``), resized as the ``resize`` stage
    resizes (up axis estimated), and its index entry (frames, gravity, ...)."""
    entry = scene_entry(open_scene(root, name), root, 0, False)
    with tempfile.TemporaryDirectory() as tmp:
        info = resize_scene(entry, "auto", cfg.resize, Path(tmp) / "scene.npz")
        scene = load_scene(Path(tmp) / "scene.npz")
    return scene, info



def load_fixture(path: Path, cfg: Config) -> tuple[SceneFrames, dict[str, Any]]:
    """:func:`load_real_scene` of the scene folder ``path`` (``<root>/<scene name>``)."""
    return load_real_scene(Path(path).parent, Path(path).name, cfg)
