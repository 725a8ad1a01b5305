"""Diagnostic stage ``overfit``: RNR-Map++ trained on one training scene and rendered on that scene's own frames.

The autoencoder of the proposed variant (``weight``, ``pe``) is trained as ``train_autoencoder`` trains it, on the
single scene ``overfit_scene`` of the training split for ``overfit_steps`` steps; that scene's map is then built
from its map frames and its Full frames are rendered (Table I's measures, the oracle beside).  A machinery bug
(cell indices against the renderer's lookup, axis or yaw conventions, ray ranges, the depth loss) shows as a model
that cannot even reproduce the frames it was trained on."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from rnr.config import Config
from rnr.data.store import load_split
from rnr.evaluation.recon import LpipsMetric, build_scene_map, evaluate_scene, sample_renders
from rnr.io.atomic import atomic_write_json
from rnr.model import Variant, load_model
from rnr.training.autoencoder import train_autoencoder
from studies.common import paths, run_study_stage, study_file, with_changes
from studies.recon_diagnostics.figures import example_grid

ARGUMENTS = paths("resized", "metrics", "figure")


def main(cfg: Config, resized: Path, metrics: Path, figure: Path) -> str:
    own = study_file("recon_diagnostics")
    steps, index = int(own["overfit_steps"]), int(own["overfit_scene"])
    cfg = with_changes(cfg, {"train_autoencoder.steps": steps, "eval_recon.lpips": False})
    variant = Variant(cfg.weight, cfg.pe)
    scene = load_split(resized, "train")[index]
    with tempfile.TemporaryDirectory() as tmp:
        summary = train_autoencoder(cfg, variant, [scene], Path(tmp) / "model.pt", Path(tmp) / "checkpoint.pt")
        model = load_model(Path(tmp) / "model.pt", cfg.model, variant)
    gmap, stats = build_scene_map(model, scene, cfg)
    result = evaluate_scene(model, gmap, scene, cfg, LpipsMetric(False))
    shown = sample_renders(model, gmap, scene, np.array([0, len(scene) // 2, int(np.asarray(scene.map_frames)[1])]))
    examples = [{"label": f"frame {i}", "gt": shown["gt"][k], "flat": shown["oracle"][k], "pred": shown["pred"][k],
                 "sensor_depth": shown["gt_depth"][k] / 1000.0, "pred_depth": shown["depth"][k]}
                for k, i in enumerate(shown["frames"])]
    out = {"scene": scene.name, "variant": variant.tag, "steps": steps, "seconds": summary["seconds"],
           "final_batch_psnr": summary["final_psnr"], "seen": result["seen"], "full": result["full"], "map": stats,
           "history": summary["history"]}
    atomic_write_json(metrics, out)
    example_grid(examples, figure, f"RNR-Map++ overfit to {scene.name} ({steps} steps), its own frames")
    full = result["full"]
    return (f"{scene.name}, {steps} steps: Full {full['psnr']:.2f} dB ({full['psnr_over_oracle']:+.2f} over the mean "
            f"colour), depth error {full['depth_abs_m']:.3f} m")


if __name__ == "__main__":
    run_study_stage("studies.recon_diagnostics.overfit", main, __doc__, ARGUMENTS)
