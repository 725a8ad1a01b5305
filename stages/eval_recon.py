"""DVC stage ``eval_recon@<weight>-<pe>``: render Seen and Full test frames from the maps (Table I)."""

from pathlib import Path

import numpy as np
import torch

from rnr.config import Config
from rnr.data.store import load_split
from rnr.evaluation.recon import LpipsMetric, evaluate_scene, sample_renders
from rnr.io.atomic import atomic_open, atomic_write_json
from rnr.mapping import GlobalMap
from rnr.model import Variant, load_model
from stages._common import VARIANT_ARGUMENTS, paths, run_stage

SAMPLE_FRAMES = 4
ARGUMENTS = (*VARIANT_ARGUMENTS, *paths("resized", "model", "maps", "metrics", "samples"))


def main(cfg: Config, weight: bool, pe: bool, resized: Path, model: Path, maps: Path, metrics: Path,
         samples: Path) -> str:
    variant = Variant(weight=weight, pe=pe)
    net = load_model(model, cfg.model, variant)
    lpips_metric = LpipsMetric(cfg.eval_recon.lpips)
    per_scene, shown = {}, {}
    for k, scene in enumerate(load_split(resized, "test")):
        data = torch.load(maps / f"{scene.name}.pt", map_location="cpu", weights_only=True)
        gmap = GlobalMap.from_dict(data, cfg.model.map, cfg.model.encoder.latent_dim,
                                   weight=variant.weight, pe=variant.pe)
        per_scene[scene.name] = evaluate_scene(net, gmap, scene, cfg, lpips_metric)
        if k == 0:  # renders, rendered depth and the oracle of the first test scene for the figures
            shown = sample_renders(net, gmap, scene, np.linspace(0, len(scene) - 1, SAMPLE_FRAMES).round())
    result = {"variant": variant.tag, "lpips_available": lpips_metric.available, "lpips_reason": lpips_metric.reason}
    for name in ("seen", "full"):
        keys = per_scene[next(iter(per_scene))][name].keys()
        result[name] = {key: float(np.mean([s[name][key] for s in per_scene.values()])) for key in keys}
        result[name]["frames"] = int(sum(s[name]["frames"] for s in per_scene.values()))
    result["full"]["stride"] = cfg.eval_recon.full_stride
    result["scenes"] = per_scene
    atomic_write_json(metrics, result)
    with atomic_open(samples) as fh:
        np.savez_compressed(fh, **shown)
    return (f"{variant.label}: Seen PSNR {result['seen']['psnr']:.2f} dB SSIM {result['seen']['ssim']:.3f}; "
            f"Full PSNR {result['full']['psnr']:.2f} dB SSIM {result['full']['ssim']:.3f} "
            f"({result['full']['frames']} frames)")


if __name__ == "__main__":
    run_stage("eval_recon", main, __doc__, ARGUMENTS)
