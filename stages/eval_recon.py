"""DVC stage ``eval_recon@<weight>-<pe>``: render Seen and Full test frames from the maps (Table I)."""

import sys
from pathlib import Path

import numpy as np
import torch

from rnr.config import Config
from rnr.evaluation.recon import LpipsMetric, evaluate_scene, render_frame
from rnr.io.atomic import atomic_open, atomic_write_json
from rnr.mapping import GlobalMap
from rnr.training.autoencoder import load_model, load_split
from stages._common import run_stage
from stages._variant import variant_from_argv

VARIANT = variant_from_argv(sys.argv[1:])
RESIZED = Path("data/resized")
MODEL = Path(f"models/autoencoder/{VARIANT.tag}.pt")
MAPS = Path(f"data/maps/{VARIANT.tag}")
METRICS = Path(f"reports/stages/eval_recon_{VARIANT.tag}.json")
SAMPLES = Path(f"data/recon_samples/{VARIANT.tag}.npz")
SAMPLE_FRAMES = 4


def main(cfg: Config) -> str:
    model = load_model(MODEL, cfg.model, VARIANT)
    lpips_metric = LpipsMetric(cfg.eval_recon.lpips)
    per_scene, samples = {}, {}
    for k, scene in enumerate(load_split(RESIZED, "test")):
        data = torch.load(MAPS / f"{scene.name}.pt", map_location="cpu", weights_only=True)
        gmap = GlobalMap.from_dict(data, cfg.model.map, cfg.model.encoder.latent_dim,
                                   weight=VARIANT.weight, pe=VARIANT.pe)
        per_scene[scene.name] = evaluate_scene(model, gmap, scene, cfg, lpips_metric)
        if k == 0:  # renders of the first test scene for the figures
            idx = np.linspace(0, len(scene) - 1, SAMPLE_FRAMES).round().astype(int)
            samples = {"frames": idx, "gt": scene.rgb[idx],
                       "pred": np.stack([render_frame(model, gmap, scene, int(i))[0] for i in idx])}
    result = {"variant": VARIANT.tag, "lpips_available": lpips_metric.available, "lpips_reason": lpips_metric.reason}
    for name in ("seen", "full"):
        keys = per_scene[next(iter(per_scene))][name].keys()
        result[name] = {key: float(np.mean([s[name][key] for s in per_scene.values()])) for key in keys}
        result[name]["frames"] = int(sum(s[name]["frames"] for s in per_scene.values()))
    result["scenes"] = per_scene
    atomic_write_json(METRICS, result)
    with atomic_open(SAMPLES) as fh:
        np.savez_compressed(fh, **samples)
    return (f"{VARIANT.label}: Seen PSNR {result['seen']['psnr']:.2f} dB SSIM {result['seen']['ssim']:.3f}; "
            f"Full PSNR {result['full']['psnr']:.2f} dB SSIM {result['full']['ssim']:.3f} "
            f"({result['full']['frames']} frames)")


if __name__ == "__main__":
    run_stage("eval_recon", main)
