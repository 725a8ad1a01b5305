"""Tables I and II on a real RGB-D scene (the ``eval_real`` stage): the pipeline's trained models applied to a
real room that no model was trained on (``data.real``, read by :func:`rnr.data.real.load_real_scene`).

* :func:`recon_on_real_scene`: each Weight x PE variant's global map from the scene's uniformly sampled map frames
  (``resize.map_fraction``; :func:`rnr.evaluation.recon.build_scene_map`) and Table I's numbers with the oracle
  and the depth columns (:func:`rnr.evaluation.recon.evaluate_scene`) on the Seen frames and a Full set strided
  by :func:`~rnr.evaluation.recon.full_frames_stride`.
* :func:`localize_real_scene`: Table II's correlation rows (RNR-Map and RNR-Map++, without and with the particle
  filter) on every frame as one sequence with noisy relative-pose odometry (the protocol of
  :mod:`rnr.evaluation.localization`), and the image-free ``map_centre`` baseline
  (:func:`rnr.evaluation.localization.map_centre_records`).
"""

from __future__ import annotations

import dataclasses
import zlib
from typing import Any

import numpy as np
from tqdm import tqdm

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.evaluation.localization import (
    CORRELATION_METHODS,
    MAP_CENTRE,
    FrameRecord,
    evaluation_frames,
    map_centre_records,
    noisy_odometry,
    observed_centre,
    run_sequence,
)
from rnr.evaluation.recon import LpipsMetric, build_scene_map, evaluate_scene, full_frames_stride
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.net import LocalizationNet
from rnr.localization.pose import planar_pose
from rnr.mapping.fusion import GlobalMap
from rnr.model import RNRMapModel

REAL_METHODS = (*CORRELATION_METHODS, MAP_CENTRE)
"""Table II's rows on a real scene: ``rnr_map``, ``rnr_map_pf``, ``rnr_map_pp``, ``rnr_map_pp_pf``, ``map_centre``."""



def scene_seed(name: str) -> int:
    """A seed of the scene's name (CRC-32), so that each real scene draws its own odometry noise."""
    return zlib.crc32(name.encode("utf-8"))


def recon_on_real_scene(models: dict[str, RNRMapModel], scene: SceneFrames, cfg: Config, lpips_metric: LpipsMetric
                        ) -> tuple[dict[str, dict[str, Any]], dict[str, GlobalMap]]:
    """Table I on ``scene`` for each model (tag -> model): the results of
    :func:`~rnr.evaluation.recon.evaluate_scene` (``seen`` / ``full`` means, oracle, depth errors; Full every
    :func:`~rnr.evaluation.recon.full_frames_stride`-th frame) with the map's ``observed_cells_median`` (its observed
    cells: one map) and its weight head's logit spread, and each variant's map (tag -> :class:`GlobalMap`)."""
    stride = full_frames_stride(len(scene), cfg.eval_real.full_frames)
    scene_cfg = dataclasses.replace(cfg, eval_recon=dataclasses.replace(cfg.eval_recon, full_stride=stride))
    results, maps = {}, {}
    for tag, model in tqdm(models.items(), desc=f"Table I {scene.name}", unit="variant"):
        gmap, stats = build_scene_map(model, scene, cfg)
        result = evaluate_scene(model, gmap, scene, scene_cfg, lpips_metric)
        result["observed_cells_median"] = stats["observed_cells"]
        result.update({k: stats[k] for k in ("logit_std", "logit_saturated") if k in stats})
        result["map"] = stats
        results[tag], maps[tag] = result, gmap
    return results, maps


def sample_frames(scene: SceneFrames, count: int) -> np.ndarray:
    """``count`` frames [S] spread over the scene's frames that did not build its map (all frames when every one
    did): the frames the figures show."""
    seen = {int(i) for i in scene.map_frames}
    unseen = [i for i in range(len(scene)) if i not in seen] or list(range(len(scene)))
    pick = np.linspace(0, len(unseen) - 1, min(count, len(unseen))).round().astype(int)
    return np.array([unseen[k] for k in pick], dtype=np.int64)


def localize_real_scene(cfg: Config, scene: SceneFrames, models: dict[str, RNRMapModel], maps: dict[str, GlobalMap],
                        nets: dict[str, LocalizationNet]) -> dict[str, list[FrameRecord]]:
    """Table II's rows of :data:`REAL_METHODS` on every frame of ``scene`` as one sequence: the same noisy
    odometry (``eval_localization.odometry_noise_*``, drawn from ``data_seed`` and :func:`scene_seed`) for each.
    ``models``, ``maps`` and ``nets`` are keyed ``rnr_map`` (the false_false autoencoder, its map of this scene,
    the plain-rotation localizer) and ``proposed``; ``map_centre`` places every frame at the centre of the
    proposed map's observed cells."""
    ev = cfg.eval_localization
    frames = evaluation_frames(scene, 1)
    odo = noisy_odometry(planar_pose(scene.poses[frames]), ev.odometry_noise_xy, ev.odometry_noise_yaw_deg,
                         np.random.default_rng([cfg.data_seed, scene_seed(scene.name)]))
    records: dict[str, list[FrameRecord]] = {}
    for method, (key, pf) in tqdm(CORRELATION_METHODS.items(), desc=f"Table II {scene.name}", unit="method"):
        localizer = CorrelationLocalizer(models[key].encoder, nets[key], maps[key], scene.K, cfg.localizer,
                                         cfg.particle_filter if pf else None, seed=cfg.data_seed)
        records[method] = run_sequence(localizer, scene, frames, odo)
    records[MAP_CENTRE] = map_centre_records(scene, frames, observed_centre(maps["proposed"]))
    return records


def travel_m(scene: SceneFrames) -> float:
    """The camera's planar path length over the scene's frames, metres."""
    xy = planar_pose(scene.poses)[:, :2]
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
