"""DVC stage ``eval_recon@<weight>-<pe>``: render Seen and Full test frames from the maps (Table I)."""

from pathlib import Path

import numpy as np
import torch

from rnr.config import Config
from rnr.data.store import load_split
from rnr.evaluation.recon import LpipsMetric, evaluate_scene, render_frame
from rnr.io.atomic import atomic_open, atomic_write_json
from rnr.mapping import GlobalMap
from rnr.model import Variant, load_model
from stages._common import VARIANT_ARGUMENTS, run_stage

RESIZED = Path("data/resized")
SAMPLE_FRAMES = 4


def main(cfg: Config, weight: bool, pe: bool) -> str:
    variant = Variant(weight=weight, pe=pe)
    model_path = Path(f"models/autoencoder/{variant.tag}.pt")
    maps_dir = Path(f"data/maps/{variant.tag}")
    metrics_path = Path(f"reports/stages/eval_recon_{variant.tag}.json")
    samples_path = Path(f"data/recon_samples/{variant.tag}.npz")
    model = load_model(model_path, cfg.model, variant)
    lpips_metric = LpipsMetric(cfg.eval_recon.lpips)
    per_scene, samples = {}, {}
    for k, scene in enumerate(load_split(RESIZED, "test")):
        data = torch.load(maps_dir / f"{scene.name}.pt", map_location="cpu", weights_only=True)
        gmap = GlobalMap.from_dict(data, cfg.model.map, cfg.model.encoder.latent_dim,
                                   weight=variant.weight, pe=variant.pe)
        per_scene[scene.name] = evaluate_scene(model, gmap, scene, cfg, lpips_metric)
        if k == 0:  # renders of the first test scene for the figures
            idx = np.linspace(0, len(scene) - 1, SAMPLE_FRAMES).round().astype(int)
            samples = {"frames": idx, "gt": scene.rgb[idx],
                       "pred": np.stack([render_frame(model, gmap, scene, int(i))[0] for i in idx])}
    result = {"variant": variant.tag, "lpips_available": lpips_metric.available, "lpips_reason": lpips_metric.reason}
    for name in ("seen", "full"):
        keys = per_scene[next(iter(per_scene))][name].keys()
        result[name] = {key: float(np.mean([s[name][key] for s in per_scene.values()])) for key in keys}
        result[name]["frames"] = int(sum(s[name]["frames"] for s in per_scene.values()))
    result["scenes"] = per_scene
    atomic_write_json(metrics_path, result)
    with atomic_open(samples_path) as fh:
        np.savez_compressed(fh, **samples)
    return (f"{variant.label}: Seen PSNR {result['seen']['psnr']:.2f} dB SSIM {result['seen']['ssim']:.3f}; "
            f"Full PSNR {result['full']['psnr']:.2f} dB SSIM {result['full']['ssim']:.3f} "
            f"({result['full']['frames']} frames)")


if __name__ == "__main__":
    run_stage("eval_recon", main, __doc__, VARIANT_ARGUMENTS)
