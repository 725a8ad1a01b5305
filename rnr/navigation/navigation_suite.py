"""Table III in simulation: the image-goal episodes of RNR-Nav and its baselines, and their aggregation.

Every ordered pair of landmarks of the Laboratory (20) and the Corridor (12) is one episode per method
(:data:`rnr.navigation.methods.NAV_METHODS`): a :class:`~rnr.navigation.sim.SimRobot` starts at one landmark
with the other's image as its goal, a :class:`~rnr.navigation.navigator.Navigator` drives it on the maps
``replay_jackal`` built from the mapping bags, and each episode is recorded as a Jackal bag.  The ``navigate``
stage calls :func:`run_table3` and writes what it returns.  Beside the methods, ``map_centre``
(:mod:`rnr.navigation.map_centre`) scores the same episodes for an agent that ignores the goal image, and
``goal_check_tuning`` (:mod:`rnr.navigation.tuning`) says whether they are the episodes the goal check was
tuned on.
"""

from __future__ import annotations

import zlib
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from rnr.config import Config, to_dict
from rnr.data.store import load_scene
from rnr.data.synthetic import NAV_KINDS, make_scene
from rnr.evaluation.localization import observed_centre
from rnr.io.atomic import atomic_write_json
from rnr.localization.net import LocalizationNet
from rnr.localization.pose import CameraTilt
from rnr.mapping.fusion import load_map
from rnr.model import RNRMapModel, proposed_and_original
from rnr.navigation.episodes import EpisodeRecorder, landmark_pairs, run_episode
from rnr.navigation.keyframes import KeyframeAppearance
from rnr.navigation.map_centre import LABEL as MAP_CENTRE_LABEL
from rnr.navigation.map_centre import MAP_CENTRE, map_centre_episodes
from rnr.navigation.methods import LABELS, NAV_METHODS, build_method
from rnr.navigation.navigation_figures import plot_episodes, plot_goal_views
from rnr.navigation.navigator import Navigator
from rnr.navigation.occupancy import OccupancyMap
from rnr.navigation.sim import SimRobot
from rnr.navigation.tuning import tuning_protocol


def run_table3(cfg: Config, models: dict[str, RNRMapModel], nets: dict[str, LocalizationNet], maps_dir: Path,
               episodes_dir: Path, figures_dir: Path) -> dict[str, Any]:
    """Table III: every ordered landmark pair of each environment (``NAV_KINDS``) as start and goal image, for each
    method of ``NAV_METHODS``, on the maps and occupancy maps ``replay_jackal`` wrote under ``maps_dir``.  Each
    episode goes to ``episodes_dir/<method>/<env>/<start>__<goal>/`` (its bag and ``episode.json``), the two
    figures to ``figures_dir``.  Returns ``reports/navigation.json``'s content: the table (with the
    ``map_centre`` row), the inference precision, the outcomes per method, every episode's summary, the
    map-centre agent's episodes and which episodes the goal check was tuned on."""
    variants = proposed_and_original(cfg)
    results = {m: [] for m in NAV_METHODS}
    occupancies, centre_episodes, landmarks = {}, [], {}
    for kind in NAV_KINDS:
        scene = make_scene(cfg.synthetic, cfg.data_seed, kind)
        landmarks[kind] = list(scene.landmarks)
        occ = OccupancyMap.load(maps_dir / kind / "occupancy.npz")
        occupancies[kind] = occ
        mapping = load_scene(maps_dir / kind / "mapping.npz")  # the mapping bag's frames: the keyframe check's
        keyframes = KeyframeAppearance.from_scene(mapping, cfg.navigation)
        maps = {k: load_map(maps_dir / kind / f"map_{k}.pt", cfg.model.map, cfg.model.encoder.latent_dim,
                            weight=v.weight, pe=v.pe) for k, v in variants.items()}
        floor = float(np.asarray(mapping.T_align)[2, 3])
        pairs = landmark_pairs([m.name for m in scene.landmarks])
        centre_episodes += map_centre_episodes(kind, scene.landmarks, pairs, observed_centre(maps["proposed"]),
                                               cfg.navigation.sim.success_m)
        for method in NAV_METHODS:
            for start, goal in tqdm(pairs, desc=f"{kind} {method}", unit="episode", leave=False):
                seed = zlib.crc32(f"{cfg.data_seed}/{kind}/{start}/{goal}".encode())
                robot = SimRobot(scene, cfg.navigation, seed)
                # the map's world is the simulator's shifted by the floor estimate of the mapping bag
                tilt = CameraTilt(robot.tilt.height + floor, robot.tilt.pitch, robot.tilt.roll)
                robot.tilt = tilt
                localizer, locate_goal = build_method(method, cfg, models, nets, maps, robot.K, tilt, seed, occ,
                                                      keyframes)
                navigator = Navigator(localizer, occ, cfg.navigation, locate_goal)
                recorder = EpisodeRecorder()
                result = run_episode(robot, navigator, kind, method, start, goal, cfg.navigation, on_frame=recorder)
                where = episodes_dir / method / kind / f"{start}__{goal}"
                recorder.write(where / "bag", cfg.bags, tilt)
                atomic_write_json(where / "episode.json", result.summary())
                results[method].append(result)
    table = {}
    for method, res in results.items():
        row = success_counts([(r.env, r.success) for r in res])
        ms = [m for r in res for m in r.loc_ms]
        row["loc_ms"] = float(np.median(ms)) if ms else None  # None: no episode got as far as localizing
        row["loc_ms_mean"] = float(np.mean(ms)) if ms else None
        row["goal_ms"] = float(np.median([r.goal_ms for r in res])) if res else None  # locating the goal image
        table[method] = row
    table[MAP_CENTRE] = success_counts([(e["env"], e["success"]) for e in centre_episodes]) | {
        "loc_ms": None, "goal_ms": None}  # no image: nothing localized, no goal located
    failures = {m: {r.reason: sum(x.reason == r.reason for x in res) for r in res} for m, res in results.items()}
    failures[MAP_CENTRE] = {e["reason"]: sum(x["reason"] == e["reason"] for x in centre_episodes)
                            for e in centre_episodes}
    episodes = [{k: v for k, v in r.summary().items() if k not in ("truth", "estimates", "actions", "events")}
                for res in results.values() for r in res]
    plot_episodes(results, occupancies, cfg, figures_dir / "navigation_trajectories.png")
    plot_goal_views(results, {k: make_scene(cfg.synthetic, cfg.data_seed, k) for k in NAV_KINDS}, cfg,
                    figures_dir / "navigation_goal_views.png", method="rnr_nav_check")
    return {"navigation": table, "inference": to_dict(cfg.inference), "outcomes": failures, "episodes": episodes,
            "map_centre_episodes": centre_episodes, "goal_check_tuning": tuning_protocol(cfg.data_seed, landmarks)}


def success_counts(outcomes: list[tuple[str, bool]]) -> dict[str, dict[str, Any]]:
    """A Table III row from (environment, success) per episode: ``k`` of ``n`` and ``success`` per environment of
    ``NAV_KINDS`` and in ``total`` (NaN success where an environment has no episode)."""
    row: dict[str, dict[str, Any]] = {kind: {"k": sum(ok for env, ok in outcomes if env == kind),
                                             "n": sum(env == kind for env, _ in outcomes)} for kind in NAV_KINDS}
    row["total"] = {"k": sum(row[kind]["k"] for kind in NAV_KINDS), "n": sum(row[kind]["n"] for kind in NAV_KINDS)}
    for entry in row.values():
        entry["success"] = entry["k"] / entry["n"] if entry["n"] else float("nan")
    return row


def table3_summary(table: dict[str, Any]) -> str:
    """The stage's one-line summary of Table III (``run_table3(...)["navigation"]``)."""
    labels = LABELS | {MAP_CENTRE: MAP_CENTRE_LABEL}
    return "; ".join(f"{labels[m]}: {t['total']['k']}/{t['total']['n']} (lab {t['laboratory']['k']}/"
                     f"{t['laboratory']['n']}, corridor {t['corridor']['k']}/{t['corridor']['n']}), "
                     f"loc {_ms(t['loc_ms'])} ms, goal located in {_ms(t['goal_ms'])} ms" for m, t in table.items())


def _ms(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1f}"
