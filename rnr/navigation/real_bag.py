"""The replay of a real robot's log (a ROS 2 bag, :mod:`rnr.io.bags`): map from its first part, localize the rest.

The log's first ``real_bag.replay.map_share`` of frames is the mapping drive: its frames are resampled to
f = 128 and aligned to a z-up world with the floor at 0 by gravity estimated from their depth (``up: auto``, as
``resize`` does: the log's own world may have any up axis), and the maps of RNR-Map and RNR-Map++ are built from
``resize.map_fraction`` of them, uniformly, as for the test scenes.  The rest of the log is one sequence in the
same world, stepped with the bag's own wheel odometry through Table II's correlation methods (``rnr_map``,
``rnr_map_pf``, ``rnr_map_pp``, ``rnr_map_pp_pf``: :data:`rnr.evaluation.localization.CORRELATION_METHODS`)
and scored against the bag's reference poses (e_dist, e_ori, RR within ``eval_localization.success_m``).  The
known part of each pose (camera height, pitch, roll) comes from the reference poses, as in Table II.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from rnr.config import Config
from rnr.errors import DataError
from rnr.evaluation.localization import (
    CORRELATION_METHODS,
    LABELS,
    FrameRecord,
    records_to_arrays,
    run_sequence,
    summarise,
)
from rnr.io.bags import BagFrame, read_jackal_bag
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.net import LocalizationNet
from rnr.localization.pose import apply_delta, planar_pose
from rnr.model import RNRMapModel
from rnr.navigation.record import bag_to_scene_frames
from rnr.navigation.replay import build_maps, odometry_deltas
from rnr.reporting.localization_figures import plot_trajectories

FIGURE_METHODS = ("rnr_map_pf", "rnr_map_pp_pf")


def split_log(frames: list[BagFrame], map_share: float) -> int:
    """How many of the log's first frames map: ``round(map_share * n)``, leaving at least one on each side."""
    n = len(frames)
    if n < 2:
        raise DataError(f"the log has {n} synchronised frame(s); mapping and localizing need at least 2")
    return min(n - 1, max(1, round(map_share * n)))


def dead_reckoning(odometry: np.ndarray, truth: np.ndarray, success_m: float) -> dict[str, float]:
    """The odometry alone from the true first pose (what the localizers are not given): e_dist (m), RR and the
    end's error, for reading the methods' numbers against."""
    deltas = odometry_deltas(odometry)
    track = [truth[0]]
    for d in deltas[1:]:
        track.append(apply_delta(track[-1], d))
    e = np.linalg.norm(np.stack(track)[:, :2] - truth[:, :2], axis=1)
    return {"e_dist": float(e.mean()), "rr": float((e < success_m).mean()), "end_error_m": float(e[-1])}


def read_log(bag: Path | str, cfg: Config) -> list[BagFrame]:
    """The synchronised frames of the log ``bag`` on the topics of ``cfg.real_bag.topics`` (odometry and reference
    poses required)."""
    return read_jackal_bag(bag, cfg.real_bag.topics)


def replay_log(cfg: Config, models: dict[str, RNRMapModel], nets: dict[str, LocalizationNet], frames: list[BagFrame],
               name: str, figure: Path | None = None) -> dict[str, Any]:
    """``reports/real_bag.json`` of the log ``name``'s ``frames`` (:func:`read_log`; module docstring):
    ``real_bag`` = Table II's numbers per method, ``log`` = what was mapped and localized, the gravity found, the
    odometry alone; ``figure``: the filters' tracks over the RNR-Map++ map."""
    ev = cfg.eval_localization
    n_map = split_log(frames, cfg.real_bag.replay.map_share)
    mapping = bag_to_scene_frames(frames[:n_map], cfg.resize, "mapping", map_fraction=cfg.resize.map_fraction,
                                  up="auto")
    drive = bag_to_scene_frames(frames[n_map:], cfg.resize, "drive", T_align=mapping.T_align)
    odometry = np.stack([f.odometry for f in frames[n_map:]]).astype(np.float64)
    maps, stats = build_maps(mapping, models, cfg)
    steps, deltas = np.arange(len(drive)), odometry_deltas(odometry)
    out: dict[str, Any] = {}
    records: dict[str, list[FrameRecord]] = {}
    for method, (key, pf) in tqdm(CORRELATION_METHODS.items(), desc="replay_real_bag", unit="method"):
        localizer = CorrelationLocalizer(models[key].encoder, nets[key], maps[key], drive.K, cfg.localizer,
                                         cfg.particle_filter if pf else None, seed=cfg.data_seed)
        records[method] = run_sequence(localizer, drive, steps, deltas)
        out[method] = summarise(records[method], ev.success_m)
    if figure is not None:
        g = maps["proposed"].grid
        plot_trajectories({f"{name}/{m}": records_to_arrays(records[m]) for m in FIGURE_METHODS},
                          {name: ((maps["proposed"].N > 0).numpy(), g.origin_xy, g.cell_size)},
                          FIGURE_METHODS, LABELS, figure,
                          title="A robot's log: the filters' tracks over the maps of its first part (grey: observed)")
    log = {"bag": name, "frames": len(frames), "mapping_frames": n_map, "map_frames": len(mapping.map_frames),
           "localized_frames": len(drive), "gravity": mapping.info["gravity"],
           "freg_ms": {k: s["freg_ms_median"] for k, s in stats.items()},
           "observed_cells": {k: s["observed_cells"] for k, s in stats.items()},
           "odometry_alone": dead_reckoning(odometry, planar_pose(drive.poses), ev.success_m)}
    return {"real_bag": out, "log": log}


def replay_summary(result: dict[str, Any]) -> str:
    """The stage's one-line summary of :func:`replay_log`'s result."""
    log = result["log"]
    methods = ", ".join(f"{LABELS[m]} e_dist {r['e_dist']:.3f} m / RR {100 * r['rr']:.1f} %"
                        for m, r in result["real_bag"].items())
    return (f"{log['frames']} frames ({log['mapping_frames']} mapping, {log['map_frames']} in the maps, "
            f"{log['localized_frames']} localized): {methods}; odometry alone RR "
            f"{100 * log['odometry_alone']['rr']:.1f} %")

