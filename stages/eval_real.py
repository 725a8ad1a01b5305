"""DVC stage ``eval_real@<i>``: Tables I and II on the real scene ``data.real[i]`` with the pipeline's models.

The scene (``--scene-dir``, ScanNet's layout) is read and resized as ``prepare_data`` and ``resize`` read theirs
(:mod:`rnr.data.real`); Table I's four variants render it from its maps, Table II's RNR-Map / RNR-Map++ rows and the
``map_centre`` baseline localize every frame (:mod:`rnr.evaluation.real_scenes`). A scene that cannot be read
(no valid depth, gravity or floor not found) stops the stage with an error naming it, or, with
``data.skip_bad_frames: true``, is recorded as skipped.
"""

import json
import os
import time
from pathlib import Path

from rnr.config import Config, ConfigError
from rnr.data.real import find_real_scene, load_real_scene, refuse_training_scenes, scene_folder
from rnr.errors import DataError
from rnr.evaluation.localization import records_to_arrays, summarise
from rnr.evaluation.real_scenes import (
    REAL_METHODS,
    localize_real_scene,
    recon_on_real_scene,
    sample_frames,
    travel_m,
)
from rnr.evaluation.recon import LpipsMetric, full_frames_stride, sample_renders
from rnr.io.atomic import atomic_write_json
from rnr.localization.net import load_localization_nets
from rnr.model import Variant, load_variants
from rnr.reporting.figures import plot_message
from rnr.reporting.localization_figures import plot_trajectories
from rnr.reporting.real_table import METHOD_LABELS
from rnr.reporting.recon_table import VARIANT_LABELS, VARIANT_ORDER, plot_recon_samples, recon_metrics
from stages._common import paths, run_stage

SAMPLE_FRAMES = 4
SHOWN = ("false_false", "true_true")  # the variants the figure renders, as Table I's figure
ARGUMENTS = (("scene", {"help": "the scene's name in data.real"}),
             *paths("scene_dir", "manifest", "autoencoders", "localizers", "out", "recon_figure", "track_figure"))


def main(cfg: Config, scene: str, scene_dir: Path, manifest: Path, autoencoders: Path, localizers: Path, out: Path,
         recon_figure: Path, track_figure: Path) -> str:
    """Scene ``scene`` of ``data.real`` (its folder ``scene_dir``); the models in ``autoencoders``/<variant>.pt and
    ``localizers``/<method>.pt; refused when the prepared training split (``manifest``) holds it."""
    t0 = time.perf_counter()
    real = find_real_scene(cfg, scene)
    if os.path.normpath(scene_dir) != os.path.normpath(scene_folder(real)):
        raise ConfigError(f"eval_real: --scene-dir {scene_dir} is not data.real's {scene_folder(real)} for {scene}")
    refuse_training_scenes(cfg, json.loads(manifest.read_text()))
    try:
        frames = load_real_scene(real, cfg)
    except DataError as err:
        if not cfg.data.skip_bad_frames:
            raise
        atomic_write_json(out, {"scene": scene, "skipped": str(err)})
        for figure in (recon_figure, track_figure):
            plot_message(f"skipped: {err}", figure, title=f"Real scene {scene}")
        return f"{scene}: skipped (data.skip_bad_frames): {err}"
    models = load_variants(cfg, {t: Variant(*(f == "true" for f in t.split("_"))) for t in VARIANT_ORDER},
                           autoencoders)
    lpips_metric = LpipsMetric(cfg.eval_recon.lpips)
    results, maps = recon_on_real_scene(models, frames, cfg, lpips_metric)
    shown = sample_frames(frames, SAMPLE_FRAMES)
    plot_recon_samples({t: sample_renders(models[t], maps[t], frames, shown) for t in SHOWN}, recon_figure,
                       {t: VARIANT_LABELS[t] for t in SHOWN},
                       suptitle=f"Real scene {scene}: renders of frames that did not build the map")
    proposed = Variant(cfg.weight, cfg.pe).tag
    keyed = {"rnr_map": "false_false", "proposed": proposed}
    nets = load_localization_nets(localizers, cfg.localizer)
    records = localize_real_scene(cfg, frames, {k: models[t] for k, t in keyed.items()},
                                  {k: maps[t] for k, t in keyed.items()}, nets)
    g = maps[proposed].grid
    plot_trajectories({f"{scene}/{m}": records_to_arrays(records[m]) for m in REAL_METHODS},
                      {scene: ((maps[proposed].N > 0).numpy(), g.origin_xy, g.cell_size)}, REAL_METHODS, METHOD_LABELS,
                      track_figure, title=f"Real scene {scene}: every frame localized as one sequence "
                                          f"(grey: observed cells)")
    table2 = {m: summarise(records[m], cfg.eval_localization.success_m) for m in REAL_METHODS}
    result = {"scene": scene, "folder": str(scene_folder(real)), "up": real.up, "frames": len(frames),
              "source_frames": frames.info["source_frames"], "dropped": frames.info["dropped"],
              "map_frames": int(len(frames.map_frames)),
              "full_stride": full_frames_stride(len(frames), cfg.eval_real.full_frames),
              "gravity": frames.info["gravity"], "travel_m": round(travel_m(frames), 3),
              "lpips_reason": lpips_metric.reason, "recon": recon_metrics(results)["recon"],
              "maps": {t: r["map"] for t, r in results.items()}, "proposed": proposed, "localization": table2,
              "seconds": round(time.perf_counter() - t0, 1)}
    atomic_write_json(out, result)
    r = result["recon"]
    return (f"{scene}: {len(frames)} frames; Full PSNR RNR-Map {r['false_false']['full']['psnr']:.2f} dB, RNR-Map++ "
            f"{r['true_true']['full']['psnr']:.2f} dB (oracle {r['oracle']['full']['psnr']:.2f} dB); e_dist / RR "
            + ", ".join(f"{m} {table2[m]['e_dist']:.2f} m / {100 * table2[m]['rr']:.0f} %" for m in REAL_METHODS)
            + f" ({result['seconds']:.0f} s)")


if __name__ == "__main__":
    run_stage("eval_real", main, __doc__, ARGUMENTS)
