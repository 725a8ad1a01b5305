"""Table I's evaluation of one trained model for the studies: the main ``build_maps`` and ``eval_recon`` stages'
computation in one step, without keeping the maps."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rnr.config import Config
from rnr.data.store import load_split
from rnr.evaluation.recon import LpipsMetric, build_scene_map, evaluate_scene
from rnr.inference.fast_encoder import with_inference_precision
from rnr.model import Variant, load_model


def evaluate_model(cfg: Config, variant: Variant, model_path: Path, resized: Path) -> dict[str, Any]:
    """Table I's figures of one trained model, as the main ``build_maps`` and ``eval_recon`` stages compute them
    (the maps built at ``inference`` precision, rendered by the model as trained; the maps are not kept): Seen
    and Full means over the test scenes of ``resized`` (the ``resize`` stage's output), the median F_reg time, and
    every scene's figures."""
    mapper = with_inference_precision(load_model(model_path, cfg.model, variant), cfg.inference)
    model = load_model(model_path, cfg.model, variant)
    lpips_metric = LpipsMetric(cfg.eval_recon.lpips)
    per_scene = {}
    for scene in load_split(resized, "test"):
        gmap, stats = build_scene_map(mapper, scene, cfg)
        per_scene[scene.name] = {**evaluate_scene(model, gmap, scene, cfg, lpips_metric), "map": stats}
    result: dict[str, Any] = {"variant": variant.tag, "lpips_available": lpips_metric.available,
                              "lpips_reason": lpips_metric.reason}
    for name in ("seen", "full"):
        keys = next(iter(per_scene.values()))[name].keys()
        result[name] = {key: float(np.mean([s[name][key] for s in per_scene.values()])) for key in keys}
        result[name]["frames"] = int(sum(s[name]["frames"] for s in per_scene.values()))
    result["freg_ms_median"] = round(float(np.median([s["map"]["freg_ms_median"] for s in per_scene.values()])), 3)
    result["scenes"] = per_scene
    return result


def recon_line(result: dict[str, Any]) -> str:
    """One line of :func:`evaluate_model`'s result: Seen and Full PSNR / SSIM."""
    return (f"Seen PSNR {result['seen']['psnr']:.2f} dB SSIM {result['seen']['ssim']:.3f}; Full PSNR "
            f"{result['full']['psnr']:.2f} dB SSIM {result['full']['ssim']:.3f} ({result['full']['frames']} frames)")
