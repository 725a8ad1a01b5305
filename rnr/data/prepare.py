"""``prepare_data``: select the scenes of each split and list their kept and dropped frames.

Synthetic scenes are generated into ``<out>/<split>/<scene>/`` in ScanNet's export layout; ScanNet
scenes stay where they are (``data.<split>.root``).  Either way every scene is then read through
the same ScanNet reader, and each frame is checked: a non-finite or non-rigid pose, or a depth
image without a single valid pixel, drops the frame, with the reason counted in the manifest.  A
missing or corrupt file, and a pose far off the rest of the trajectory, stop with an error naming the
file and frame, or, with ``data.skip_bad_frames``, drop the frame (``unreadable``, ``outlier_pose``).
A scene whose colour and depth cameras barely overlap (a wrong intrinsic) is an error naming the file.

The manifest (``<out>/manifest.json``)::

    {"splits": {"train": {"source" (synthetic | scannet | mixed), "robot_camera_scenes": [names], "config", "scenes": [
        {"name", "root", "source", "up", "format", "frames": [ids kept], "dropped": {"invalid_pose": [...], ...},
         "num_frames", "intrinsics": {...}}]}}, "summary": {...}}

``data.train`` may list several sources (the synthetic scenes and ScanNet-layout folders): their scenes make one
training split, each entry with its own source and up axis.

The file holds no wall times (:data:`TIMING_KEYS` go to the stage's metrics only), so generating
the same scenes again writes the same bytes and DVC sees unchanged data.
"""

from __future__ import annotations

import dataclasses
import math
import random
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from rnr.config import Config, SplitConfig, SyntheticConfig
from rnr.data.scannet import SceneReader, check_registration, list_scenes, open_scene
from rnr.data.synthetic import generate_scene
from rnr.errors import DataError
from rnr.geometry import is_valid_pose
from rnr.io.atomic import atomic_write_json

SPLITS = ("train", "test")
SPLIT_LISTS = Path(__file__).parent / "splits"
DROP_REASONS = ("invalid_pose", "empty_depth", "unreadable", "outlier_pose")
OUTLIER_FACTOR, OUTLIER_MARGIN_M = 5.0, 5.0
"""A camera farther from the trajectory's median position than ``OUTLIER_FACTOR`` times the median
camera's distance plus ``OUTLIER_MARGIN_M`` metres has an outlier pose (a room-sized trajectory: ~7 m)."""


def read_split_list(name: str) -> list[str]:
    """Scene names of the official ScanNet split list ``name`` (train, val or test)."""
    path = SPLIT_LISTS / f"scannetv2_{name}.txt"
    return [line.strip() for line in path.read_text().splitlines() if line.strip()]


def select_scannet_scenes(split: SplitConfig, seed: int, split_name: str, index: int | None = None) -> list[str]:
    """The ScanNet scene names of one split: the explicit list, or a seeded draw from the split list.

    A count draws from the scenes of ``split.split_list`` that exist under ``split.root``
    (a partial ScanNet copy is fine); asking for more than exist is an error.  ``index``: the source's place in
    ``data.<split>``'s list (errors name it; sources after the first draw from their own stream).
    """
    key = f"data.{split_name}" if index is None else f"data.{split_name}[{index}]"
    root = Path(split.root)
    if not root.is_dir():
        raise DataError(f"{key}.root: {root} is not a folder")
    available = set(list_scenes(root))
    if isinstance(split.scenes, list):
        missing = [s for s in split.scenes if s not in available]
        if missing:
            raise DataError(f"{key}.scenes: {', '.join(missing)} not found under {root} "
                            f"(expected <scene>/<scene>.sens or <scene>/color etc.)")
        return list(split.scenes)
    official = [s for s in read_split_list(split.split_list) if s in available]
    if len(official) < split.scenes:
        raise DataError(f"{key}.scenes: asked for {split.scenes} scenes of the ScanNet "
                        f"{split.split_list} list but only {len(official)} are under {root}")
    rng = random.Random(f"{seed}-{split_name}" + (f"-{index}" if index else ""))
    return sorted(rng.sample(official, split.scenes))


def synthetic_scene_seed(seed: int, split_name: str, index: int) -> int:
    """A distinct, stable seed per synthetic scene (train and test never share one)."""
    offset = {"train": 0, "test": 1_000_000}[split_name]
    return int(np.random.SeedSequence([seed, offset + index]).generate_state(1)[0])


def _generate_one(args: tuple[SyntheticConfig, int, Path]) -> dict[str, Any]:
    cfg, seed, out_dir = args
    return generate_scene(cfg, seed, out_dir)


def synthetic_scene_names(split_name: str, count: int) -> list[str]:
    """Names of a synthetic split's ``count`` generated scenes, in order."""
    return [f"synth_{split_name}_{i:03d}" for i in range(count)]


def synthetic_source(cfg: Config, split_name: str) -> SplitConfig | None:
    """The synthetic source of a split (at most one; ``data.train`` may also list ScanNet-layout sources)."""
    return next((s for s in cfg.data.sources(split_name) if s.source == "synthetic"), None)


def robot_camera_names(cfg: Config, split_name: str) -> list[str]:
    """The synthetic scenes of a split recorded from a robot-mounted camera: the last
    round(``synthetic.robot_camera_share`` x scenes) (halves up) of the train split's synthetic source; none of
    the test split, nor of a ScanNet source."""
    split = synthetic_source(cfg, split_name)
    if split_name != "train" or split is None:
        return []
    count = int(math.floor(cfg.synthetic.robot_camera_share * split.scenes + 0.5))
    return synthetic_scene_names(split_name, split.scenes)[split.scenes - count:]


def scene_camera_config(cfg: Config, robot_camera: bool) -> SyntheticConfig:
    """The generator settings of one scene: ``cfg.synthetic``, with the robot-mount height range if
    ``robot_camera``.  Layouts stay drawn from the same seed stream; only the camera height changes."""
    s = cfg.synthetic
    if not robot_camera:
        return s
    return dataclasses.replace(s, camera_height_min=s.robot_camera_height_min,
                               camera_height_max=s.robot_camera_height_max)


def generate_synthetic_split(cfg: Config, split_name: str, out_root: Path) -> tuple[list[str], list[dict]]:
    """Generate the synthetic scenes of one split (its synthetic source) under ``out_root``; returns names and
    stats."""
    split = synthetic_source(cfg, split_name)
    names = synthetic_scene_names(split_name, split.scenes)
    robot = set(robot_camera_names(cfg, split_name))
    jobs = [(scene_camera_config(cfg, name in robot), synthetic_scene_seed(cfg.data_seed, split_name, i),
             out_root / name)
            for i, name in enumerate(names)]
    workers = min(cfg.synthetic.workers, len(jobs))
    desc = f"generate {split_name}"
    if workers <= 1:
        stats = [_generate_one(job) for job in tqdm(jobs, desc=desc, unit="scene")]
    else:
        with ProcessPoolExecutor(workers) as pool:
            stats = list(tqdm(pool.map(_generate_one, jobs), total=len(jobs), desc=desc, unit="scene"))
    return names, stats


def _intrinsics_dict(reader: SceneReader) -> dict[str, Any]:
    intr = reader.intrinsics
    return {
        "K_color": np.asarray(intr.K_color).tolist(),
        "K_depth": np.asarray(intr.K_depth).tolist(),
        "color_size": list(intr.color_size),
        "depth_size": list(intr.depth_size),
        "depth_shift": float(intr.depth_shift),
    }


def outlier_poses(centres: dict[int, np.ndarray]) -> tuple[list[int], np.ndarray, float]:
    """Frames whose camera centre (``centres``: id -> [3]) lies too far from the trajectory's median
    position (see :data:`OUTLIER_FACTOR`), their distances, and the median distance (fewer than 3
    frames: none)."""
    if len(centres) < 3:
        return [], np.zeros(0), 0.0
    ids = sorted(centres)
    points = np.array([centres[i] for i in ids])
    distance = np.linalg.norm(points - np.median(points, axis=0), axis=1)
    typical = float(np.median(distance))
    far = distance > OUTLIER_FACTOR * typical + OUTLIER_MARGIN_M
    return [i for i, f in zip(ids, far, strict=True) if f], distance[far], typical


def check_frames(reader: SceneReader, max_frames: int, skip_bad: bool) -> tuple[list[int], dict[str, list[int]]]:
    """Kept frame ids and dropped ids by reason.

    Frames are first strided down to ``max_frames`` (0 = all).  A corrupt or missing file is an
    error unless ``skip_bad``, when it is counted under ``unreadable``.  Only with ``skip_bad`` is
    the colour image decoded here too (it costs a JPEG decode per frame); otherwise a corrupt colour
    image stops the resize stage with an error naming the file and frame.  A valid pose far from the
    rest (:func:`outlier_poses`) is an error naming its file, or with ``skip_bad`` counted under
    ``outlier_pose``.
    """
    ids = list(reader.frame_ids)
    if max_frames and len(ids) > max_frames:
        ids = [ids[i] for i in np.linspace(0, len(ids) - 1, max_frames).round().astype(int)]
    kept: list[int] = []
    dropped: dict[str, list[int]] = {r: [] for r in DROP_REASONS}
    centres: dict[int, np.ndarray] = {}
    for i in tqdm(ids, desc=f"check {reader.name}", unit="frame", leave=False):
        try:
            reader.check_files(i)
            pose = reader.read_pose(i)
            depth = reader.read_depth(i)
            if skip_bad:
                reader.read_color(i)
        except DataError:
            if not skip_bad:
                raise
            dropped["unreadable"].append(i)
            continue
        if not is_valid_pose(pose):
            dropped["invalid_pose"].append(i)
        elif not np.any(depth > 0):
            dropped["empty_depth"].append(i)
        else:
            kept.append(i)
            centres[i] = pose[:3, 3]
    far, distance, typical = outlier_poses(centres)
    if far and not skip_bad:
        shown = "; ".join(f"{reader.frame_file(i, 'pose')} (frame {i}): {d:.1f} m"
                          for i, d in zip(far[:5], distance[:5], strict=True))
        raise DataError(f"scene {reader.name}: {len(far)} frame(s) with an outlier pose, the camera far from the "
                        f"trajectory's median position (half the frames lie within {typical:.2f} m of it): {shown}"
                        f"{'; ...' if len(far) > 5 else ''} (fix them, or set data.skip_bad_frames: true to drop them)")
    dropped["outlier_pose"] = far
    kept = [i for i in kept if i not in set(far)]
    return kept, dropped


def scene_entry(reader: SceneReader, root: Path, max_frames: int, skip_bad: bool) -> dict[str, Any]:
    """The manifest entry of one scene read from ``root`` (:func:`prepare_data` adds its ``source`` and ``up``)."""
    check_registration(reader)
    kept, dropped = check_frames(reader, max_frames, skip_bad)
    if not kept:
        raise DataError(f"scene {reader.name} ({reader.path}): no valid frame "
                        f"({', '.join(f'{k}: {len(v)}' for k, v in dropped.items() if v)})")
    return {
        "name": reader.name,
        "root": str(root),
        "format": "sens" if Path(reader.path).suffix == ".sens" else "export",
        "num_frames": len(reader.frame_ids),
        "frames": kept,
        "dropped": {k: v for k, v in dropped.items() if v},
        "intrinsics": _intrinsics_dict(reader),
    }


def prepare_data(cfg: Config, out_dir: Path) -> dict[str, Any]:
    """Build ``out_dir`` (generated scenes + ``manifest.json``) for both splits; returns the manifest."""
    t0 = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    manifest: dict[str, Any] = {"splits": {}}
    gen_frames, gen_seconds = 0, 0.0
    for split_name in SPLITS:
        sources = cfg.data.sources(split_name)
        listed = isinstance(getattr(cfg.data, split_name), list)  # a list of sources: errors name the item
        scenes: list[dict[str, Any]] = []
        for k, split in enumerate(sources):
            if split.source == "synthetic":
                root = out_dir / split_name
                names, stats = generate_synthetic_split(cfg, split_name, root)
                gen_frames += sum(s["frames"] for s in stats)
                gen_seconds += sum(s["seconds"] for s in stats)
            else:
                root = Path(split.root)
                names = select_scannet_scenes(split, cfg.data_seed, split_name, k if listed else None)
            scenes += [dict(scene_entry(open_scene(root, name), root, split.max_frames, cfg.data.skip_bad_frames),
                            source=split.source, up=split.up) for name in names]
        check_unique_scenes(split_name, scenes)
        kinds = sorted({s.source for s in sources})
        manifest["splits"][split_name] = {
            "source": kinds[0] if len(kinds) == 1 else "mixed",
            "robot_camera_scenes": robot_camera_names(cfg, split_name),
            "scenes": scenes,
            "config": [dataclasses.asdict(s) for s in sources] if listed else dataclasses.asdict(sources[0]),
        }
    manifest["summary"] = summarize(manifest, time.perf_counter() - t0, gen_frames, gen_seconds)
    # a DVC output: the same scenes give the same bytes, so its hash (and every stage after it) holds
    timeless = {k: v for k, v in manifest["summary"].items() if k not in TIMING_KEYS}
    atomic_write_json(out_dir / "manifest.json", dict(manifest, summary=timeless))
    return manifest


def check_unique_scenes(split_name: str, scenes: list[dict[str, Any]]) -> None:
    """DataError naming a scene that two sources of a split both give (the resized file is named by the scene)."""
    where: dict[str, str] = {}
    for entry in scenes:
        if entry["name"] in where:
            raise DataError(f"data.{split_name}: scene {entry['name']} comes from two sources ({where[entry['name']]} "
                            f"and {entry['root']}); give each scene once")
        where[entry["name"]] = entry["root"]


TIMING_KEYS = ("seconds", "synthetic_frames_per_s")
"""Summary entries that are wall times: in the returned manifest (the stage's metrics), not in the file."""


def summarize(manifest: dict[str, Any], seconds: float, gen_frames: int, gen_seconds: float) -> dict[str, Any]:
    """Counts per split: scenes, frames kept, frames dropped by reason; generator speed."""
    summary: dict[str, Any] = {"seconds": round(seconds, 2)}
    for split_name, split in manifest["splits"].items():
        dropped: dict[str, int] = {}
        for scene in split["scenes"]:
            for reason, ids in scene["dropped"].items():
                dropped[reason] = dropped.get(reason, 0) + len(ids)
        summary[split_name] = {
            "scenes": len(split["scenes"]),
            "frames_kept": sum(len(s["frames"]) for s in split["scenes"]),
            "frames_dropped": dropped,
        }
    if gen_frames:
        summary["synthetic_frames"] = gen_frames
        summary["synthetic_frames_per_s"] = round(gen_frames / max(gen_seconds, 1e-9), 2)
    return summary
