"""From a robot's mapping bag to what RNR-Nav navigates on: RNR-Map(++) maps and the occupancy map;
and the replay of a recorded drive through the online localizer.

The same code serves a real Jackal's bags: name its topics in ``bags`` and point the stage at them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.evaluation.recon import build_scene_map
from rnr.io.bags import read_jackal_bag
from rnr.localization.pose import body_delta
from rnr.mapping import GlobalMap
from rnr.navigation.occupancy import FREE, OCCUPIED, OccupancyMap
from rnr.navigation.record import bag_to_scene_frames
from rnr.training.autoencoder import RNRMapModel


def scene_from_bag(bag: Path, cfg: Config, name: str, T_align: np.ndarray | None = None
                   ) -> tuple[SceneFrames, np.ndarray]:
    """A bag's frames at f = 128 in the z-up, floor-at-0 world, and its odometry poses [N, 3] (x, y, yaw).

    Every frame registers into the map (``map_frames`` = all).  ``T_align`` (another bag's, e.g. the
    mapping drive's) puts a second drive in the same world instead of estimating its floor anew."""
    frames = read_jackal_bag(bag, cfg.bags)
    scene = bag_to_scene_frames(frames, cfg.resize, name, map_fraction=1.0)
    if T_align is not None:
        raw = np.linalg.inv(scene.T_align)[None] @ scene.poses
        scene.poses = np.asarray(T_align)[None] @ raw
        scene.T_align = np.asarray(T_align).copy()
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
