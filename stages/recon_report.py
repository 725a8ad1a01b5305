"""DVC stage ``recon_report``: Table I (md + tex), its metrics and figures from the four variants."""

import json
from pathlib import Path

import numpy as np
import torch

from rnr.config import Config
from rnr.data.store import load_split
from rnr.io.atomic import atomic_write_json, atomic_write_text
from rnr.mapping import backproject_frames, pixel_position_encoding, pixel_weights, registration_mask
from rnr.mapping.registration import grid_for_scene
from rnr.model import Variant, frames_to_tensors, load_model
from rnr.reporting.recon_table import (
    VARIANT_ORDER,
    baseline_markdown,
    map_contribution_markdown,
    plot_recon_samples,
    plot_weight_maps,
    recon_metrics,
    table_latex,
    table_markdown,
)
from stages._common import paths, run_stage

ARGUMENTS = paths("stage_reports", "samples", "model", "resized", "tables", "figures", "metrics")


@torch.no_grad()
def weight_maps(cfg: Config, model_path: Path, resized: Path, n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Images of the first test scene and beta of the weighted (RNR-Map++, ``model_path``) encoder over them."""
    variant = Variant(weight=True, pe=True)
    model = load_model(model_path, cfg.model, variant)
    scene = load_split(resized, "test")[0]
    idx = np.linspace(0, len(scene) - 1, n).round().astype(int)
    rgb, depth, poses = frames_to_tensors(scene, idx)
    grid = grid_for_scene(scene.poses, cfg.model.map)
    points = backproject_frames(depth, torch.from_numpy(scene.K.astype(np.float32)), poses)
    mask = registration_mask(points, depth, grid, cfg.model.map)
    position = pixel_position_encoding(points, grid.origin_xy, grid.cell_size, model.encoder.pe_bands, mask)
    _, logits = model.encoder(rgb, depth.unsqueeze(1), position)
    return scene.rgb[idx], pixel_weights(logits, mask).numpy()


def main(cfg: Config, stage_reports: Path, samples: Path, model: Path, resized: Path, tables: Path, figures: Path,
         metrics: Path) -> str:
    """Table I from ``stage_reports``/{eval_recon,build_maps}_<variant>.json and the renders in
    ``samples``/<variant>.npz; the weight-map figure from the RNR-Map++ ``model`` on the first ``resized``
    test scene."""
    results = {tag: json.loads((stage_reports / f"eval_recon_{tag}.json").read_text()) for tag in VARIANT_ORDER}
    for tag, result in results.items():
        maps = json.loads((stage_reports / f"build_maps_{tag}.json").read_text())
        result["observed_cells_median"] = int(np.median([s["observed_cells"] for s in maps["scenes"].values()]))
        for key in ("logit_std", "logit_saturated"):  # weighted variants (maps built before 2026-12-17 lack them)
            values = [s[key] for s in maps["scenes"].values() if key in s]
            if values:
                result[key] = float(np.median(values))
    table = recon_metrics(results)
    reason = "" if results["true_true"]["lpips_available"] else results["true_true"]["lpips_reason"]
    contribution = "\n### How much the renders owe to the map\n\n" + map_contribution_markdown(table)
    baseline = baseline_markdown(table)
    if baseline:
        contribution += "\n### Against each frame's mean colour, and the sensor's depth\n\n" + baseline
    atomic_write_text(tables / "recon.md", table_markdown(table, reason) + contribution)
    atomic_write_text(tables / "recon.tex", table_latex(table))
    atomic_write_json(metrics, table)
    renders = {}
    for tag in ("false_false", "true_true"):
        with np.load(samples / f"{tag}.npz", allow_pickle=False) as data:
            renders[tag] = {k: data[k] for k in data.files}
    plot_recon_samples(renders, figures / "recon_samples.png",
                       {"false_false": "RNR-Map (no weight, no PE)", "true_true": "RNR-Map++ (weight + PE)"})
    plot_weight_maps(*weight_maps(cfg, model, resized), figures / "weight_maps.png")
    r = table["recon"]
    gain = r["true_true"]["full"]["psnr"] - r["false_false"]["full"]["psnr"]
    return (f"Table I: Full PSNR RNR-Map {r['false_false']['full']['psnr']:.2f} dB, RNR-Map++ "
            f"{r['true_true']['full']['psnr']:.2f} dB ({gain:+.2f} dB)")


if __name__ == "__main__":
    run_stage("recon_report", main, __doc__, ARGUMENTS)
