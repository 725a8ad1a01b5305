"""DVC stage ``replay_jackal``: from each environment's mapping bag build RNR-Map++ (and the original
RNR-Map for the baseline) and the occupancy map; then replay the recorded drive with its wheel odometry
through the online localizer (RNR-Map++ with the particle filter), through the correlation localizer
alone, and through RNR-Nav's own localization (``rnr_nav_check`` of Table III: the start check locates
the first frame like a goal image and the filter starts there; the filter also weighs each frame's
depth on the occupancy map).  A real Jackal's bags take the same path: put them under
data/bags/<env>_mapping/bag and <env>_drive/bag and name their topics in ``bags``."""

import io
import json
import time
from pathlib import Path

import numpy as np
import torch

from rnr.config import Config, to_dict
from rnr.data.store import save_scene
from rnr.errors import DataError
from rnr.evaluation.localization import run_sequence, summarise
from rnr.inference.fast_encoder import with_inference_precision
from rnr.io.atomic import atomic_write_bytes, atomic_write_json
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.pose import camera_tilt
from rnr.navigation.keyframes import KeyframeAppearance
from rnr.navigation.methods import build_method
from rnr.navigation.replay import (
    build_maps,
    occupancy_agreement,
    occupancy_from_scene,
    odometry_deltas,
    replay_drive,
    scene_from_bag,
)
from rnr.navigation.replay_figures import plot_replay
from rnr.training.autoencoder import Variant, load_model
from rnr.training.localizer import load_localization_net
from stages._common import run_stage

KINDS = ("laboratory", "corridor")
BAGS = Path("data/bags")
OUT = Path("data/jackal")
METRICS = Path("reports/replay.json")


def main(cfg: Config) -> str:
    t0 = time.perf_counter()
    variants = {"proposed": Variant(cfg.weight, cfg.pe), "rnr_map": Variant(False, False)}
    models = {k: with_inference_precision(load_model(Path(f"models/autoencoder/{v.tag}.pt"), cfg.model, v),
                                          cfg.inference) for k, v in variants.items()}
    out, panels = {}, []
    for kind in KINDS:
        scene, _ = scene_from_bag(BAGS / f"{kind}_mapping" / "bag", cfg, kind)
        save_scene(OUT / kind / "mapping.npz", scene)
        maps, stats = build_maps(scene, models, cfg)
        for key, gmap in maps.items():
            buf = io.BytesIO()
            torch.save(gmap.to_dict(), buf)
            atomic_write_bytes(OUT / kind / f"map_{key}.pt", buf.getvalue())
        occ = occupancy_from_scene(scene, cfg)
        occ.save(OUT / kind / "occupancy.npz")
        env = read_environment(BAGS / f"{kind}_mapping" / "environment.json")
        truth = np.array([[c == "1" for c in row] for row in env["occupancy"]["rows"]])
        agreement = occupancy_agreement(occ, truth, tuple(env["occupancy"]["origin"]), env["occupancy"]["resolution"])
        drive, odometry = scene_from_bag(BAGS / f"{kind}_drive" / "bag", cfg, f"{kind}_drive", T_align=scene.T_align)
        net = load_localization_net(Path("models/localizer/proposed.pt"), cfg.localization)[0]
        frames, deltas = np.arange(len(drive)), odometry_deltas(odometry)
        tracker = CorrelationLocalizer(models["proposed"].encoder, net, maps["proposed"], drive.K, cfg.localization,
                                       cfg.particle_filter, seed=cfg.seed)
        records = run_sequence(tracker, drive, frames, deltas)
        summary = summarise(records, cfg.localization.success_m)
        # the correlation localizer alone on the same frames: how much of the track is the filter's doing
        single = CorrelationLocalizer(models["proposed"].encoder, net, maps["proposed"], drive.K, cfg.localization)
        single_summary = summarise(run_sequence(single, drive, frames, deltas), cfg.localization.success_m)
        nav_records, checks = replay_as_rnr_nav(cfg, models, maps, scene, occ, drive, frames, deltas)
        out[kind] = {"mapping_frames": len(scene), "drive_frames": len(drive), "floor": scene.info.get("gravity"),
                     "freg_ms": {k: s["freg_ms_median"] for k, s in stats.items()},
                     "observed_cells": {k: s["observed_cells"] for k, s in stats.items()},
                     "occupancy": agreement | {"shape": list(occ.shape)}, "localization_pf": summary,
                     "localization_correlation": single_summary,
                     "localization_nav": summarise(nav_records, cfg.localization.success_m) | {"start_checks": checks}}
        panels.append((kind, occ, {"RNR-Map++ w/ PF": records, "RNR-Nav + goal check": nav_records}))
    plot_replay(panels, cfg, Path("reports/figures/replay_jackal.png"))
    atomic_write_json(METRICS, {"replay": out, "inference": to_dict(cfg.inference),
                                "seconds": round(time.perf_counter() - t0, 1)})
    return "; ".join(f"{k}: {v['drive_frames']} frames, e_dist {v['localization_pf']['e_dist']:.3f} m, "
                     f"RR {100 * v['localization_pf']['rr']:.1f} % (correlation alone "
                     f"{100 * v['localization_correlation']['rr']:.1f} %, "
                     f"as RNR-Nav {100 * v['localization_nav']['rr']:.1f} %), "
                     f"{v['localization_pf']['ms']:.1f} ms/frame, "
                     f"obstacle recall {v['occupancy']['obstacle_recall']:.2f}" for k, v in out.items())


def replay_as_rnr_nav(cfg: Config, models: dict, maps: dict, mapping, occ, drive, frames: np.ndarray,
                      deltas: np.ndarray) -> tuple[list, list[dict]]:
    """The drive through RNR-Nav's localization (``rnr_nav_check``): the start check (``navigation.start_check``,
    retried every ``navigation.start_check_every`` frames until found) and the filter with the depth's
    occupancy likelihood (``navigation.track_scan``).  Returns the frame records and the start-check events."""
    keyframes = KeyframeAppearance.from_scene(mapping, cfg.navigation) if cfg.navigation.goal_photo else None
    track, locate = build_method("rnr_nav_check", cfg, models, maps, drive.K, camera_tilt(drive.poses[0]), cfg.seed,
                                 occ, keyframes)
    min_confidence = getattr(locate, "min_confidence", cfg.navigation.goal_min_confidence)
    return replay_drive(track, drive, frames, deltas, locate if cfg.navigation.start_check else None,
                        cfg.navigation.start_check_every, min_confidence)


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


if __name__ == "__main__":
    run_stage("replay_jackal", main)
