"""Sim-to-real stage ``eval_real@<design>-<variant>``: Table I on each real scene of ``data.real`` (never trained on)
for the model that ``train@<design>-<variant>`` trained, as the main ``eval_real`` stage computes it
(:func:`rnr.evaluation.real_scenes.recon_on_real_scene`: the oracle, PSNR over it, rendered depth error)."""

from __future__ import annotations

from pathlib import Path

from rnr.config import Config
from rnr.data.real import load_real_scene
from rnr.evaluation.real_scenes import recon_on_real_scene
from rnr.evaluation.recon import LpipsMetric
from rnr.inference.fast_encoder import with_inference_precision
from rnr.io.atomic import atomic_write_json
from rnr.model import Variant, load_model
from studies.common import SCENE_DIRS, check_real_scene_dirs, paths, run_study_stage, variant_arg
from studies.renderer_design.design import design_config
from studies.sim_to_real.study import STUDY

ARGUMENTS = (("design", {"type": str, "help": "a name of the study's designs"}),
             ("variant", {"type": variant_arg, "help": "a variant tag, e.g. true_true"}),
             SCENE_DIRS, *paths("model", "metrics"))

KEPT = ("psnr", "ssim", "oracle_psnr", "psnr_over_oracle", "depth_abs_m", "depth_abs_rel", "map_gain_db", "frames")
"""The Full and Seen figures kept per scene."""


def main(params: Config, design: str, variant: Variant, scene_dirs: list[Path], model: Path, metrics: Path) -> str:
    cfg = design_config(params, design, STUDY)
    check_real_scene_dirs(cfg, scene_dirs, "sim_to_real.eval_real")
    net = with_inference_precision(load_model(model, cfg.model, variant), cfg.inference)
    lpips_metric = LpipsMetric(False)  # PSNR, SSIM and depth are the study's figures
    out = {"design": design, "variant": variant.tag, "scenes": {}}
    for real in cfg.data.real:
        scene = load_real_scene(real, cfg)
        results, _ = recon_on_real_scene({variant.tag: net}, scene, cfg, lpips_metric)
        r = results[variant.tag]
        out["scenes"][real.scene] = {
            "frames": len(scene), **{s: {k: r[s][k] for k in KEPT if k in r[s]} for s in ("seen", "full")}}
    atomic_write_json(metrics, out)
    return f"{variant.label}, design {design}: " + "; ".join(
        f"{name} Full {s['full']['psnr']:.2f} dB ({s['full']['psnr_over_oracle']:+.2f} over the mean colour), depth "
        f"{s['full']['depth_abs_m']:.3f} m" for name, s in out["scenes"].items())


if __name__ == "__main__":
    run_study_stage("studies.sim_to_real.eval_real", main, __doc__, ARGUMENTS)
