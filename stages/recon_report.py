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
    map_contribution_markdown,
    plot_recon_samples,
    plot_weight_maps,
    recon_metrics,
    table_latex,
    table_markdown,
)
from stages._common import run_stage

RESIZED = Path("data/resized")
TABLES = Path("reports/tables")
FIGURES = Path("reports/figures")
METRICS = Path("reports/recon.json")


@torch.no_grad()
def weight_maps(cfg: Config, n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Images of the first test scene and beta of the weighted (RNR-Map++) encoder over them."""
    variant = Variant(weight=True, pe=True)
    model = load_model(Path(f"models/autoencoder/{variant.tag}.pt"), cfg.model, variant)
    scene = load_split(RESIZED, "test")[0]
    idx = np.linspace(0, len(scene) - 1, n).round().astype(int)
    rgb, depth, poses = frames_to_tensors(scene, idx)
    grid = grid_for_scene(scene.poses, cfg.model.map)
    points = backproject_frames(depth, torch.from_numpy(scene.K.astype(np.float32)), poses)
    mask = registration_mask(points, depth, grid, cfg.model.map)
    position = pixel_position_encoding(points, grid.origin_xy, grid.cell_size, model.encoder.pe_bands, mask)
    _, logits = model.encoder(rgb, depth.unsqueeze(1), position)
    return scene.rgb[idx], pixel_weights(logits, mask).numpy()


def main(cfg: Config) -> str:
    results = {tag: json.loads(Path(f"reports/stages/eval_recon_{tag}.json").read_text()) for tag in VARIANT_ORDER}
    for tag, result in results.items():
        maps = json.loads(Path(f"reports/stages/build_maps_{tag}.json").read_text())
        result["observed_cells_median"] = int(np.median([s["observed_cells"] for s in maps["scenes"].values()]))
        for key in ("logit_std", "logit_saturated"):  # weighted variants (maps built before 2026-12-17 lack them)
            values = [s[key] for s in maps["scenes"].values() if key in s]
            if values:
                result[key] = float(np.median(values))
    metrics = recon_metrics(results)
    reason = "" if results["true_true"]["lpips_available"] else results["true_true"]["lpips_reason"]
    contribution = "\n### How much the renders owe to the map\n\n" + map_contribution_markdown(metrics)
    atomic_write_text(TABLES / "recon.md", table_markdown(metrics, reason) + contribution)
    atomic_write_text(TABLES / "recon.tex", table_latex(metrics))
    atomic_write_json(METRICS, metrics)
    samples = {}
    for tag in ("false_false", "true_true"):
        with np.load(f"data/recon_samples/{tag}.npz", allow_pickle=False) as data:
            samples[tag] = {k: data[k] for k in data.files}
    plot_recon_samples(samples, FIGURES / "recon_samples.png",
                       {"false_false": "RNR-Map (no weight, no PE)", "true_true": "RNR-Map++ (weight + PE)"})
    plot_weight_maps(*weight_maps(cfg), FIGURES / "weight_maps.png")
    r = metrics["recon"]
    gain = r["true_true"]["full"]["psnr"] - r["false_false"]["full"]["psnr"]
    return (f"Table I: Full PSNR RNR-Map {r['false_false']['full']['psnr']:.2f} dB, RNR-Map++ "
            f"{r['true_true']['full']['psnr']:.2f} dB ({gain:+.2f} dB)")


if __name__ == "__main__":
    run_stage("recon_report", main, __doc__)
