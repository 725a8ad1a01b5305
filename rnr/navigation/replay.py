"""From a robot's mapping bag to what RNR-Nav navigates on: RNR-Map(++) maps and the occupancy map;
and the replay of a recorded drive through the online localizer.

The same code serves a real Jackal's bags: name its topics in ``bags`` and point the stage at them.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from rnr.config import Config
from rnr.data.store import SceneFrames, save_scene
from rnr.data.synthetic import NAV_KINDS
from rnr.errors import DataError
from rnr.evaluation.localization import FrameRecord, run_sequence, summarise
from rnr.evaluation.recon import build_scene_map
from rnr.io.bags import read_jackal_bag
from rnr.localization.api import Estimate, Localizer
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.net import LocalizationNet
from rnr.localization.pose import CameraTilt, body_delta, camera_tilt
from rnr.mapping import GlobalMap
from rnr.mapping.fusion import save_map
from rnr.model import RNRMapModel
from rnr.navigation.keyframes import KeyframeAppearance
from rnr.navigation.methods import build_method
from rnr.navigation.navigator import GoalNotFound
from rnr.navigation.occupancy import FREE, OCCUPIED, OccupancyMap
from rnr.navigation.record import bag_to_scene_frames
from rnr.navigation.replay_figures import plot_replay

LocateStart = Callable[[np.ndarray, np.ndarray, CameraTilt | None], tuple[np.ndarray, float]]
"""A ``locate_goal`` of :mod:`rnr.navigation.methods` (rgb, depth m, tilt) -> (x, y, alpha) [3], confidence; it
may raise :class:`GoalNotFound`."""


def scene_from_bag(bag: Path, cfg: Config, name: str, T_align: np.ndarray | None = None
                   ) -> tuple[SceneFrames, np.ndarray]:
    """A bag's frames at f = 128 in the z-up, floor-at-0 world, and its odometry poses [N, 3] (x, y, yaw).

    Every frame registers into the map (``map_frames`` = all).  ``T_align`` (another bag's, e.g. the
    mapping drive's) puts a second drive in the same world instead of estimating its floor anew."""
    frames = read_jackal_bag(bag, cfg.bags)
    scene = bag_to_scene_frames(frames, cfg.resize, name, map_fraction=1.0, T_align=T_align)
    odometry = np.stack([f.odometry for f in frames]).astype(np.float64)
    return scene, odometry


def odometry_deltas(odometry: np.ndarray) -> np.ndarray:
    """Body-frame deltas between consecutive odometry poses [N, 3] -> [N, 3] (row 0 NaN)."""
    out = np.full_like(odometry, np.nan)
    out[1:] = body_delta(odometry[:-1], odometry[1:])
    return out


def build_maps(scene: SceneFrames, models: dict[str, RNRMapModel], cfg: Config) -> tuple[dict[str, GlobalMap], dict]:
    """The global map of every model (keyed like ``models``) from all frames of ``scene``, and F_reg stats."""
    maps, stats = {}, {}
    for key, model in models.items():
        maps[key], stats[key] = build_scene_map(model, scene, cfg)
    return maps, stats


def occupancy_from_scene(scene: SceneFrames, cfg: Config) -> OccupancyMap:
    """The occupancy map of a mapping drive (height band, floor free, the drive's own track free)."""
    return OccupancyMap.from_frames(scene.depth_m, scene.K, scene.poses, cfg.navigation)


def occupancy_agreement(occ: OccupancyMap, truth: np.ndarray, truth_origin: tuple[float, float],
                        truth_resolution: float) -> dict[str, float]:
    """Compare with a ground-truth occupancy grid (bool [U, V], True = obstacle) on the cells both cover:
    recall of true obstacles among known cells, share of cells called free that are truly free, and the
    share of the truly free floor the map knows to be free."""
    uv = np.stack(np.meshgrid(np.arange(occ.shape[0]), np.arange(occ.shape[1]), indexing="ij"), -1).reshape(-1, 2)
    xy = occ.cell_to_world(uv)
    t = np.floor((xy - np.asarray(truth_origin)) / truth_resolution).astype(np.int64)
    inside = (t[:, 0] >= 0) & (t[:, 0] < truth.shape[0]) & (t[:, 1] >= 0) & (t[:, 1] < truth.shape[1])
    state = occ.state.reshape(-1)[inside]
    true_obstacle = truth[t[inside, 0], t[inside, 1]]
    called_free, called_occ = state == FREE, state == OCCUPIED
    known_obstacles = true_obstacle & (called_free | called_occ)
    return {"obstacle_recall": float(called_occ[known_obstacles].mean()) if known_obstacles.any() else float("nan"),
            "free_precision": float((~true_obstacle[called_free]).mean()) if called_free.any() else float("nan"),
            "free_coverage": float(called_free[~true_obstacle].mean()) if (~true_obstacle).any() else float("nan")}


def start_check(locate_start: LocateStart, rgb: np.ndarray, depth: np.ndarray, tilt: CameraTilt | None,
                min_confidence: float, frame: int) -> dict:
    """Locate one drive frame as RNR-Nav locates a goal image (its start check).

    Returns the event ``{"frame", "found", "ms"}`` plus ``x, y, yaw, confidence`` when found, or ``reason``
    (the :class:`GoalNotFound` reason, or ``low_confidence`` below ``min_confidence``) when not."""
    t0 = time.perf_counter()
    event: dict = {"frame": int(frame)}
    try:
        xya, confidence = locate_start(rgb, depth, tilt)
    except GoalNotFound as err:
        event.update(found=False, reason=err.reason)
    else:
        xya = np.asarray(xya, dtype=np.float64)
        if xya.shape != (3,) or not np.isfinite(xya).all():
            raise ValueError(f"locate_start must return a finite (x, y, alpha) [3], got {xya.tolist()}")
        if not float(confidence) >= min_confidence:
            event.update(found=False, reason="low_confidence", confidence=float(confidence))
        else:
            event.update(found=True, x=float(xya[0]), y=float(xya[1]), yaw=float(xya[2]), confidence=float(confidence))
    event["ms"] = 1e3 * (time.perf_counter() - t0)
    return event


class StartChecked:
    """A :class:`~rnr.localization.api.Localizer` that runs RNR-Nav's start check before the wrapped one: on the
    first step, and while none has found the start every ``check_every`` steps (0: the first only), the frame
    is located with ``locate_start`` (:func:`start_check`); when found, ``localizer`` restarts around that pose
    and takes no odometry for the frame.  A step's ``ms`` includes its check; ``events`` holds the checks
    (``frame`` = the step number since ``reset``)."""

    def __init__(self, localizer: Localizer, locate_start: LocateStart, check_every: int = 0,
                 min_confidence: float = -math.inf):
        self.localizer, self.locate_start = localizer, locate_start
        self.check_every, self.min_confidence = int(check_every), float(min_confidence)
        self.reset()

    def reset(self, initial: np.ndarray | None = None) -> None:
        self.localizer.reset(initial)
        self.events: list[dict] = []
        self.found = initial is not None
        self.steps = 0

    def step(self, rgb: np.ndarray, depth: np.ndarray, odometry_delta: np.ndarray | None,
             tilt: CameraTilt | None = None) -> Estimate:
        k, self.steps = self.steps, self.steps + 1
        check_ms = 0.0
        if not self.found and (k == 0 or (self.check_every > 0 and k % self.check_every == 0)):
            event = start_check(self.locate_start, rgb, depth, tilt, self.min_confidence, k)
            self.events.append(event)
            check_ms = event["ms"]
            if event["found"]:
                self.found = True
                self.localizer.reset(np.array([event["x"], event["y"], event["yaw"]]))
                odometry_delta = None  # the localizer starts at this frame's pose: nothing to move it by
        est = self.localizer.step(rgb, depth, odometry_delta, tilt=tilt)
        return replace(est, ms=float(est.ms) + check_ms)


def replay_drive(localizer: Localizer, scene: SceneFrames, frames: np.ndarray, deltas: np.ndarray,
                 locate_start: LocateStart | None = None, check_every: int = 0, min_confidence: float = -math.inf
                 ) -> tuple[list[FrameRecord], list[dict]]:
    """Step ``localizer`` through the recorded ``frames`` of a drive (odometry ``deltas`` [len(frames), 3], row 0
    unused) the way RNR-Nav starts: with ``locate_start`` the first frame gets a :func:`start_check`, and when
    it finds the pose the localizer restarts around it (``reset(pose)``, no odometry for that frame).  While
    none has found it the check is tried again every ``check_every`` frames (0: the first frame only) and the
    localizer runs from its own heatmaps meanwhile (:class:`StartChecked`).  Without ``locate_start`` this is
    :func:`rnr.evaluation.localization.run_sequence`.

    Returns one record per frame (its ``ms`` includes that frame's check) and the start-check events (``frame``:
    the drive frame)."""
    if locate_start is None:
        return run_sequence(localizer, scene, frames, deltas), []
    checked = StartChecked(localizer, locate_start, check_every, min_confidence)
    records = run_sequence(checked, scene, frames, deltas)
    return records, [dict(e, frame=int(frames[e["frame"]])) for e in checked.events]




def replay_environments(cfg: Config, models: dict[str, RNRMapModel], nets: dict[str, LocalizationNet],
                        bags_dir: Path, out_dir: Path, figure_path: Path) -> dict[str, Any]:
    """The ``replay_jackal`` stage: for each environment of ``NAV_KINDS``, RNR-Map++ / RNR-Map and the occupancy map
    from ``bags_dir/<env>_mapping/bag`` (written to ``out_dir/<env>/``: ``mapping.npz``, ``map_<method>.pt``,
    ``occupancy.npz``), then the drive ``bags_dir/<env>_drive/bag`` replayed with its wheel odometry through the
    online localizer (RNR-Map++ with the particle filter and ``nets['proposed']``), through the correlation
    localizer alone and through RNR-Nav's own localization.  Returns ``reports/replay.json``'s ``replay`` section;
    the trajectories figure goes to ``figure_path``."""
    out, panels = {}, []
    for kind in NAV_KINDS:
        scene, _ = scene_from_bag(bags_dir / f"{kind}_mapping" / "bag", cfg, kind)
        save_scene(out_dir / kind / "mapping.npz", scene)
        maps, stats = build_maps(scene, models, cfg)
        for key, gmap in maps.items():
            save_map(out_dir / kind / f"map_{key}.pt", gmap)
        occ = occupancy_from_scene(scene, cfg)
        occ.save(out_dir / kind / "occupancy.npz")
        env = read_environment(bags_dir / f"{kind}_mapping" / "environment.json")
        truth = np.array([[c == "1" for c in row] for row in env["occupancy"]["rows"]])
        agreement = occupancy_agreement(occ, truth, tuple(env["occupancy"]["origin"]), env["occupancy"]["resolution"])
        drive, odometry = scene_from_bag(bags_dir / f"{kind}_drive" / "bag", cfg, f"{kind}_drive",
                                         T_align=scene.T_align)
        net = nets["proposed"]
        frames, deltas = np.arange(len(drive)), odometry_deltas(odometry)
        tracker = CorrelationLocalizer(models["proposed"].encoder, net, maps["proposed"], drive.K, cfg.localizer,
                                       cfg.particle_filter, seed=cfg.data_seed)
        records = run_sequence(tracker, drive, frames, deltas)
        summary = summarise(records, cfg.eval_localization.success_m)
        # the correlation localizer alone on the same frames: how much of the track is the filter's doing
        single = CorrelationLocalizer(models["proposed"].encoder, net, maps["proposed"], drive.K, cfg.localizer)
        single_summary = summarise(run_sequence(single, drive, frames, deltas), cfg.eval_localization.success_m)
        nav_records, checks = replay_as_rnr_nav(cfg, models, nets, maps, scene, occ, drive, frames, deltas)
        out[kind] = {"mapping_frames": len(scene), "drive_frames": len(drive), "floor": scene.info.get("gravity"),
                     "freg_ms": {k: s["freg_ms_median"] for k, s in stats.items()},
                     "observed_cells": {k: s["observed_cells"] for k, s in stats.items()},
                     "occupancy": agreement | {"shape": list(occ.shape)}, "localization_pf": summary,
                     "localization_correlation": single_summary,
                     "localization_nav": summarise(nav_records, cfg.eval_localization.success_m)
                     | {"start_checks": checks}}
        panels.append((kind, occ, {"RNR-Map++ w/ PF": records, "RNR-Nav + goal check": nav_records}))
    plot_replay(panels, cfg, figure_path)
    return out


def replay_summary(out: dict[str, Any]) -> str:
    """The stage's one-line summary of :func:`replay_environments`' result."""
    return "; ".join(f"{k}: {v['drive_frames']} frames, e_dist {v['localization_pf']['e_dist']:.3f} m, "
                     f"RR {100 * v['localization_pf']['rr']:.1f} % (correlation alone "
                     f"{100 * v['localization_correlation']['rr']:.1f} %, "
                     f"as RNR-Nav {100 * v['localization_nav']['rr']:.1f} %), "
                     f"{v['localization_pf']['ms']:.1f} ms/frame, "
                     f"obstacle recall {v['occupancy']['obstacle_recall']:.2f}" for k, v in out.items())


def replay_as_rnr_nav(cfg: Config, models: dict, nets: dict, maps: dict, mapping, occ, drive, frames: np.ndarray,
                      deltas: np.ndarray) -> tuple[list, list[dict]]:
    """The drive through RNR-Nav's localization (``rnr_nav_check``): the start check
    (``navigation.goal_check.start_check``, retried every ``navigation.goal_check.start_check_every`` frames until
    found) and the filter with the depth's occupancy likelihood (``navigation.goal_check.track_scan``).  Returns the
    frame records and the start-check events."""
    keyframes = (KeyframeAppearance.from_scene(mapping, cfg.navigation) if cfg.navigation.goal_check.goal_photo
                 else None)
    track, locate = build_method("rnr_nav_check", cfg, models, nets, maps, drive.K, camera_tilt(drive.poses[0]),
                                 cfg.data_seed, occ, keyframes)
    min_confidence = getattr(locate, "min_confidence", cfg.navigation.planner.goal_min_confidence)
    return replay_drive(track, drive, frames, deltas, locate if cfg.navigation.goal_check.start_check else None,
                        cfg.navigation.goal_check.start_check_every, min_confidence)


def read_environment(path: Path) -> dict:
    """The simulator's ground truth beside a mapping bag; a missing or damaged file is a DataError naming it."""
    try:
        env = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataError(f"{path}: no such file (record_jackal writes it beside the mapping bag)") from None
    except ValueError as err:
        raise DataError(f"{path}: not JSON ({err})") from None
    occupancy = env.get("occupancy") if isinstance(env, dict) else None
    missing = [k for k in ("rows", "origin", "resolution") if not isinstance(occupancy, dict) or k not in occupancy]
    if missing:
        keys = ", ".join(f"occupancy.{k}" for k in missing)
        raise DataError(f"{path}: not an environment file of record_jackal (no {keys})")
    return env
