"""DVC stage ``eval_localization``: Table II on the test scenes (correlation, particle filter, Loc-NeRF).

The evaluation itself is :mod:`rnr.evaluation.localization_suite`; this stage loads the models, maps and
nets, runs it scene by scene and writes ``reports/localization.json``, the per-frame tracks and the figures.
"""

import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rnr.config import Config, to_dict
from rnr.data.store import load_split
from rnr.evaluation.localization import LABELS, METHODS
from rnr.evaluation.localization_suite import assemble, evaluate_scene, pooled_errors
from rnr.io.atomic import atomic_open, atomic_write_json
from rnr.localization.net import load_localization_nets
from rnr.mapping.fusion import load_map
from rnr.model import Variant, load_variants
from rnr.reporting.localization_figures import plot_error_cdfs, plot_heatmaps, plot_trajectories
from stages._common import paths, run_stage

EXAMPLES = 3  # scenes whose mid-sequence heatmap is drawn
ARGUMENTS = paths("resized", "maps", "autoencoders", "localizers", "out", "tracks", "figures")


def main(cfg: Config, resized: Path, maps: Path, autoencoders: Path, localizers: Path, out: Path, tracks: Path,
         figures: Path) -> str:
    """``maps``/<variant>/<scene>.pt, ``autoencoders``/<variant>.pt and ``localizers``/<method>.pt as the earlier
    stages wrote them; Table II to ``out``, the per-frame tracks to ``tracks``, the figures into ``figures``."""
    t0 = time.perf_counter()
    variants = {"rnr_map": Variant(False, False), "proposed": Variant(cfg.weight, cfg.pe)}
    models = load_variants(cfg, variants, autoencoders)
    nets = load_localization_nets(localizers, cfg.localizer)
    scenes = load_split(resized, "test")
    results = []
    for index, scene in enumerate(tqdm(scenes, desc="eval_localization", unit="scene")):
        scene_maps = {k: load_map(maps / v.tag / f"{scene.name}.pt", cfg.model.map, cfg.model.encoder.latent_dim,
                                  weight=v.weight, pe=v.pe) for k, v in variants.items()}
        results.append(evaluate_scene(cfg, scene, index, models, scene_maps, nets, with_example=index < EXAMPLES))
    table2 = assemble(cfg, results)
    table2.update({"inference": to_dict(cfg.inference), "threads": torch.get_num_threads(),
                   "seconds": round(time.perf_counter() - t0, 1)})
    per_frame = {f"{res.name}/{m}": arrays for res in results for m, arrays in res.tracks.items()}
    with atomic_open(tracks, "wb") as fh:
        np.savez_compressed(fh, **{f"{k}/{a}": v for k, arrs in per_frame.items() for a, v in arrs.items()})
    plot_error_cdfs({LABELS[m]: pooled_errors(results, m, common_to=METHODS) for m in METHODS},
                    cfg.eval_localization.success_m, figures / "loc_error_cdf.png")
    plot_trajectories(per_frame, {res.name: res.observed for res in results}, ("rnr_map_pf", "rnr_map_pp_pf"),
                      LABELS, figures / "loc_trajectories.png")
    plot_heatmaps([res.example for res in results if res.example is not None], figures / "loc_heatmaps.png")
    atomic_write_json(out, table2)
    table = table2["details"]
    return (f"{len(scenes)} scenes, {table['rnr_map_pp_pf']['frames']} frames: " + ", ".join(
        f"{LABELS[m]} {table[m]['e_dist']:.3f} m / RR {100 * table[m]['rr']:.1f} % / {table[m]['ms']:.1f} ms"
        for m in METHODS) + f"; kidnap recovered {table2['kidnapping']['recovered']}/{len(scenes)}")


if __name__ == "__main__":
    run_stage("eval_localization", main, __doc__, ARGUMENTS)
