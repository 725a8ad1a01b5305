"""Compact per-scene storage of resized frames (one ``.npz`` per scene, loaded without pickle)."""

from __future__ import annotations

import json
import zipfile
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rnr.errors import DataError
from rnr.io.atomic import atomic_open

FORMAT_VERSION = 1


@dataclass
class SceneFrames:
    """The resized frames of one scene in its z-up, floor-at-0 world.

    rgb ``[N, H, W, 3]`` uint8; depth ``[N, H, W]`` uint16 millimetres (0 = invalid);
    poses ``[N, 4, 4]`` float64 camera-to-world; K ``[3, 3]`` with fx = fy = focal;
    frame_ids ``[N]`` the source frame numbers; map_frames ``[M]`` indices into N (the
    uniformly sampled frames used to build maps); T_align ``[4, 4]`` source world -> this world.
    """

    name: str
    rgb: np.ndarray
    depth: np.ndarray
    poses: np.ndarray
    K: np.ndarray
    frame_ids: np.ndarray
    map_frames: np.ndarray
    T_align: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def depth_m(self) -> np.ndarray:
        """``[N, H, W]`` float32 depth in metres."""
        return self.depth.astype(np.float32) / 1000.0

    def __len__(self) -> int:
        return len(self.frame_ids)


ARRAYS = ("rgb", "depth", "poses", "K", "frame_ids", "map_frames", "T_align")


def save_scene(path: Path | str, scene: SceneFrames) -> None:
    """Write ``scene`` to ``path`` (compressed npz, atomically)."""
    meta = {"format_version": FORMAT_VERSION, "name": scene.name, "info": scene.info}
    arrays = {k: getattr(scene, k) for k in ARRAYS}
    with atomic_open(path, "wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **arrays)


def load_scene(path: Path | str) -> SceneFrames:
    """Read a scene written by :func:`save_scene`; a damaged or foreign file is a DataError."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: data[k] for k in ARRAYS}
    except FileNotFoundError:
        raise DataError(f"{path}: no such scene file (run the resize stage)") from None
    except (KeyError, ValueError, OSError, zipfile.BadZipFile, json.JSONDecodeError) as err:
        raise DataError(f"{path}: not a readable resized scene ({err})") from None
    if meta.get("format_version") != FORMAT_VERSION:
        raise DataError(f"{path}: format version {meta.get('format_version')} != {FORMAT_VERSION}")
    n = len(arrays["frame_ids"])
    for key in ("rgb", "depth", "poses"):
        if len(arrays[key]) != n:
            raise DataError(f"{path}: {key} has {len(arrays[key])} frames, frame_ids has {n}")
    return SceneFrames(name=meta["name"], info=meta["info"], **arrays)


class LazyScenes(Sequence):
    """The scenes of ``paths`` as a sequence that reads a scene when it is indexed and keeps at most ``cache``
    of them in memory (least recently used dropped first).  Training draws give the same scenes as from a
    list of all of them loaded up front, so results do not depend on ``cache``; only memory does (one
    process holds ``cache`` scenes, not the whole split).  Missing files are refused at construction."""

    def __init__(self, paths: list[Path | str], cache: int):
        if cache < 1:
            raise ValueError(f"LazyScenes: cache must be >= 1 scene, got {cache}")
        self.paths = [Path(p) for p in paths]
        missing = [str(p) for p in self.paths if not p.is_file()]
        if missing:
            raise DataError(f"{missing[0]}: no such scene file (run the resize stage)"
                            + (f"; {len(missing) - 1} more missing" if len(missing) > 1 else ""))
        self.cache = int(cache)
        self._loaded: OrderedDict[int, SceneFrames] = OrderedDict()
        self.loads = 0
        """How many times a file was read (a cache miss each)."""

    def __len__(self) -> int:
        return len(self.paths)

    def __getitem__(self, i: int) -> SceneFrames:  # type: ignore[override]
        if not isinstance(i, (int, np.integer)):
            raise TypeError(f"LazyScenes indices are integers, got {type(i).__name__}")
        i = int(i)
        if not -len(self) <= i < len(self):
            raise IndexError(f"scene {i} of {len(self)}")
        i %= len(self)
        if i in self._loaded:
            self._loaded.move_to_end(i)
            return self._loaded[i]
        scene = load_scene(self.paths[i])
        self.loads += 1
        self._loaded[i] = scene
        while len(self._loaded) > self.cache:
            self._loaded.popitem(last=False)
        return scene


def load_split(resized_dir: Path, split: str, cache: int = 0) -> Sequence[SceneFrames]:
    """Every resized scene of ``split`` (in ``index.json`` order): all read now (``cache`` 0), or a
    :class:`~rnr.data.store.LazyScenes` that reads them when drawn and keeps ``cache`` in memory."""
    index_path = resized_dir / "index.json"
    try:
        index = json.loads(index_path.read_text())
    except FileNotFoundError:
        raise DataError(f"{index_path}: missing (run the resize stage)") from None
    paths = [resized_dir / split / s["file"] for s in index["splits"][split]["scenes"]]
    if not paths:
        raise DataError(f"{index_path}: split {split} has no scenes")
    if cache:
        return LazyScenes(paths, cache)
    return [load_scene(p) for p in paths]
