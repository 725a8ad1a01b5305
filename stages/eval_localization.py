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
from rnr.evaluation.localization_suite import assemble, evaluate_scene, load_nets, pooled_errors
from rnr.inference.fast_encoder import with_inference_precision
from rnr.io.atomic import atomic_open, atomic_write_json
from rnr.mapping.fusion import load_map
from rnr.model import Variant, load_model
from rnr.reporting.localization_figures import plot_error_cdfs, plot_heatmaps, plot_trajectories
from stages._common import run_stage

RESIZED = Path("data/resized")
OUT_JSON = Path("reports/localization.json")
TRACKS = Path("data/localization/tracks.npz")
FIGURES = Path("reports/figures")
EXAMPLES = 3  # scenes whose mid-sequence heatmap is drawn


def main(cfg: Config) -> str:
    t0 = time.perf_counter()
    variants = {"rnr_map": Variant(False, False), "proposed": Variant(cfg.weight, cfg.pe)}
    models = {k: with_inference_precision(load_model(Path(f"models/autoencoder/{v.tag}.pt"), cfg.model, v),
                                          cfg.inference) for k, v in variants.items()}
    nets = load_nets(cfg, Path("models/localizer"))
    scenes = load_split(RESIZED, "test")
    results = []
    for index, scene in enumerate(tqdm(scenes, desc="eval_localization", unit="scene")):
        maps = {k: load_map(Path(f"data/maps/{v.tag}/{scene.name}.pt"), cfg.model.map, cfg.model.encoder.latent_dim,
                            weight=v.weight, pe=v.pe) for k, v in variants.items()}
        results.append(evaluate_scene(cfg, scene, index, models, maps, nets, with_example=index < EXAMPLES))
    out = assemble(cfg, results)
    out.update({"inference": to_dict(cfg.inference), "threads": torch.get_num_threads(),
                "seconds": round(time.perf_counter() - t0, 1)})
    tracks = {f"{res.name}/{m}": arrays for res in results for m, arrays in res.tracks.items()}
    with atomic_open(TRACKS, "wb") as fh:
        np.savez_compressed(fh, **{f"{k}/{a}": v for k, arrs in tracks.items() for a, v in arrs.items()})
    plot_error_cdfs({LABELS[m]: pooled_errors(results, m) for m in METHODS}, cfg.eval_localization.success_m,
                    FIGURES / "loc_error_cdf.png")
    plot_trajectories(tracks, {res.name: res.observed for res in results}, ("rnr_map_pf", "rnr_map_pp_pf"), LABELS,
                      FIGURES / "loc_trajectories.png")
    plot_heatmaps([res.example for res in results if res.example is not None], FIGURES / "loc_heatmaps.png")
    atomic_write_json(OUT_JSON, out)
    table = out["details"]
    return (f"{len(scenes)} scenes, {table['rnr_map_pp_pf']['frames']} frames: " + ", ".join(
        f"{LABELS[m]} {table[m]['e_dist']:.3f} m / RR {100 * table[m]['rr']:.1f} % / {table[m]['ms']:.1f} ms"
        for m in METHODS) + f"; kidnap recovered {out['kidnapping']['recovered']}/{len(scenes)}")


if __name__ == "__main__":
    run_stage("eval_localization", main, __doc__)
