"""Diagnostic stage ``ceiling``: how much a 2D map can carry about colour at all.

Each test scene's map frames fill a per-cell, per-height-band colour table (:mod:`band_colours`); every Full
frame (``eval_recon.full_stride``) is painted from it at its true 3D points (sensor depth, so the geometry is
exact) and scored against the frame's own mean colour (Table I's oracle) on the same frames, for every band count
and cell size of the study's params.  No network is involved: it is an upper bound for any renderer of such a map
that draws each (cell, band) in one colour.  :func:`ceiling_results` is shared with ``ceiling_real`` (the real
scenes of ``data.real``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from skimage.metrics import peak_signal_noise_ratio
from tqdm import tqdm

from rnr.config import Config, MapConfig
from rnr.data.store import SceneFrames, load_split
from rnr.evaluation.recon import evaluation_sets, image_metrics, mean_colour_image
from rnr.io.atomic import atomic_write_json, atomic_write_text
from rnr.mapping.registration import MapGrid, grid_for_scene
from studies.common import paths, run_study_stage, study_file
from studies.recon_diagnostics.band_colours import band_table, paint_frame_masked
from studies.recon_diagnostics.figures import example_grid

ARGUMENTS = paths("resized", "metrics", "table", "figure")


def ceiling_results(scenes: list[tuple[SceneFrames, np.ndarray]], bands_list: list[int], divisions: list[int],
                    mc: MapConfig, example_frame: int | None = None) -> tuple[list[dict[str, Any]], list[dict]]:
    """One row per (cell division, band count) over ``scenes`` (each with the indices of its Full frames): mean
    painted PSNR, the mean-colour oracle's PSNR on the same frames, their difference, the share of pixels painted,
    and the same comparison on the painted pixels only (``painted_pixels_*``: the table against the frame's mean
    colour there); and example panels of the first scene's frame ``example_frame`` (1 band and the most bands)."""
    results, examples = [], []
    for division in divisions:
        for bands in bands_list:
            rows = []
            for s, (scene, frames) in enumerate(tqdm(scenes, desc=f"ceiling {bands} bands / {division}",
                                                     unit="scene")):
                base = grid_for_scene(scene.poses, mc)
                grid = MapGrid(base.origin_xy, base.size * division, base.cell_size / division)
                tab = band_table(scene, np.asarray(scene.map_frames), grid, mc, bands)
                for i in frames:
                    flat = mean_colour_image(scene.rgb[i])
                    painted, mask = paint_frame_masked(tab, scene, int(i), mc, flat)
                    truth = scene.rgb[i]
                    on = [peak_signal_noise_ratio(truth[mask], x[mask], data_range=255) if mask.any() else np.nan
                          for x in (painted, flat)]
                    rows.append((image_metrics(painted, truth)["psnr"], image_metrics(flat, truth)["psnr"],
                                 float(mask.mean()), *on))
                    if s == 0 and i == example_frame and division == 1 and bands in (1, max(bands_list)):
                        examples.append({"label": f"{bands} band(s), {grid.cell_size:g} m", "gt": scene.rgb[i],
                                         "flat": flat, "pred": painted, "sensor_depth": scene.depth[i] / 1000.0})
            r = np.array(rows)
            results.append({"bands": bands, "cell_size": mc.cell_size / division, "frames": len(r),
                            "psnr": float(r[:, 0].mean()), "oracle_psnr": float(r[:, 1].mean()),
                            "psnr_over_oracle": float(r[:, 0].mean() - r[:, 1].mean()),
                            "painted_share": float(r[:, 2].mean()),
                            "painted_pixels_psnr": float(np.nanmean(r[:, 3])),
                            "painted_pixels_oracle_psnr": float(np.nanmean(r[:, 4])),
                            "painted_pixels_over_oracle": float(np.nanmean(r[:, 3] - r[:, 4]))})
    return results, examples


def ceiling_table(results: list[dict[str, Any]]) -> list[str]:
    """The markdown rows of :func:`ceiling_results`."""
    lines = ["| cell [m] | height bands | painted PSNR [dB] | mean colour PSNR [dB] | painted - mean colour [dB] "
             "| pixels painted | on those pixels: painted - mean colour [dB] |", "|--:|--:|--:|--:|--:|--:|--:|"]
    return lines + [f"| {x['cell_size']:g} | {x['bands']} | {x['psnr']:.2f} | {x['oracle_psnr']:.2f} | "
                    f"{x['psnr_over_oracle']:+.2f} | {x['painted_share']:.0%} | "
                    f"{x['painted_pixels_over_oracle']:+.2f} |" for x in results]


def paper_row(results: list[dict[str, Any]], mc: MapConfig) -> dict[str, Any]:
    """The row at the paper's cell size with 8 bands (else the first)."""
    return next((x for x in results if x["cell_size"] == mc.cell_size and x["bands"] == 8), results[0])


def main(cfg: Config, resized: Path, metrics: Path, table: Path, figure: Path) -> str:
    own = study_file("recon_diagnostics")
    mc = cfg.model.map
    scenes = [(scene, evaluation_sets(scene, cfg.eval_recon.full_stride, 0)["full"])
              for scene in load_split(resized, "test")]
    results, examples = ceiling_results(scenes, own["bands"], own["cell_divisions"], mc, example_frame=40)
    atomic_write_json(metrics, {"full_stride": cfg.eval_recon.full_stride, "results": results})
    lines = ceiling_table(results)
    lines.append(f"\n{results[0]['frames']} Full frames of the test scenes (every {cfg.eval_recon.full_stride}th); "
                 "each frame painted at its sensor-depth points from the map frames' per-(cell, band) mean colour.")
    atomic_write_text(table, "\n".join(lines) + "\n")
    example_grid(examples, figure, "Painted from a per-cell, per-height-band colour table (true depth)")
    paper = paper_row(results, mc)
    return (f"{len(results)} settings; at s = {paper['cell_size']:g} m with {paper['bands']} bands: "
            f"{paper['psnr_over_oracle']:+.2f} dB over each frame's mean colour")


if __name__ == "__main__":
    run_study_stage("studies.recon_diagnostics.ceiling", main, __doc__, ARGUMENTS)
