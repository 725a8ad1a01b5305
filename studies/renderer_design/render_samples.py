"""Renderer-design stage ``render_samples@<design>``: pictures of what one design's RNR-Map++ renders.

A figure of ``render_samples.frames`` of test scene ``render_samples.scene`` (studies/renderer_design/params.yaml):
per frame the ground truth, the frame painted with its own mean colour (Table I's oracle), the render from the map of
the scene's map frames (as Table I builds it), the sensor's depth and the rendered depth, with each render's PSNR and
its margin over the mean colour in the panel title, so a reader sees whether a Table I figure is a scene or fog."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import torch

from rnr.config import Config, ConfigError
from rnr.data.store import load_split
from rnr.evaluation.recon import build_scene_map, image_metrics, sample_renders
from rnr.inference.fast_encoder import with_inference_precision
from rnr.model import Variant, load_model
from rnr.reporting.figures import save_figure
from studies.common import paths, run_study_stage, study_file
from studies.renderer_design.design import STUDY, design_config, designs

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen, as rnr.reporting.figures does)

VARIANT = Variant(weight=True, pe=True)
"""The proposed model, the one every design was trained for."""
DEPTH_RANGE_M = 6.0


def render_settings(study: str = STUDY) -> tuple[list[str], str, list[int]]:
    """``render_samples`` of the study's params: (designs, test scene, frames); a ConfigError if it is malformed or
    names a design the study does not compare."""
    own = study_file(study).get("render_samples")
    if (not isinstance(own, dict) or not isinstance(own.get("designs"), list) or not own["designs"]
            or not isinstance(own.get("scene"), str) or not isinstance(own.get("frames"), list) or not own["frames"]):
        raise ConfigError(f"studies/{study}/params.yaml: render_samples must hold a non-empty list designs, a test "
                          "scene name scene and a non-empty list frames")
    unknown = [d for d in own["designs"] if d not in designs(study)]
    if unknown:
        raise ConfigError(f"studies/{study}/params.yaml: render_samples.designs {unknown} are not compared")
    return [str(d) for d in own["designs"]], own["scene"], [int(f) for f in own["frames"]]


def sample_figure(samples: dict[str, np.ndarray], title: str, figure: Path) -> None:
    """Rows: frames; columns: truth, mean colour, render, sensor depth, rendered depth (``sample_renders``' arrays)."""
    rows = len(samples["frames"])
    fig, ax = plt.subplots(rows, 5, figsize=(12, 2.1 * rows + 0.5), squeeze=False)
    for r, frame in enumerate(samples["frames"]):
        gt = samples["gt"][r]
        scores = {k: image_metrics(samples[k][r], gt)["psnr"] for k in ("pred", "oracle")}
        panels = [(gt, f"frame {frame}: ground truth"),
                  (samples["oracle"][r], f"mean colour {scores['oracle']:.2f} dB"),
                  (samples["pred"][r], f"render {scores['pred']:.2f} dB ({scores['pred'] - scores['oracle']:+.2f})")]
        for c, (image, text) in enumerate(panels):
            ax[r, c].imshow(image)
            ax[r, c].set_title(text, fontsize=9)
        ax[r, 3].imshow(samples["gt_depth"][r] / 1000.0, vmin=0, vmax=DEPTH_RANGE_M, cmap="viridis")
        ax[r, 3].set_title("sensor depth (0-6 m)", fontsize=9)
        ax[r, 4].imshow(samples["depth"][r], vmin=0, vmax=DEPTH_RANGE_M, cmap="viridis")
        ax[r, 4].set_title("rendered depth", fontsize=9)
    finish_figure(fig, ax, title, figure)


def finish_figure(fig: plt.Figure, ax: np.ndarray, title: str, figure: Path) -> None:
    """Every panel of ``ax`` [rows, columns] without ticks, ``title`` above them, the PNG written to ``figure``."""
    for a in ax.flat:
        a.set_xticks([])
        a.set_yticks([])
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    save_figure(fig, figure)  # Agg backend, PNG written atomically, figure closed


def main(params: Config, design: str, resized: Path, model: Path, figure: Path) -> str:
    _, scene_name, frames = render_settings()
    cfg = design_config(params, design, STUDY)
    found = [s for s in load_split(resized, "test") if s.name == scene_name]
    if not found:
        raise ConfigError(f"render_samples.scene: no test scene {scene_name!r} in {resized}")
    scene = found[0]
    bad = [f for f in frames if not 0 <= f < len(scene)]
    if bad:
        raise ConfigError(f"render_samples.frames: {bad} outside scene {scene_name}'s {len(scene)} frames")
    net = with_inference_precision(load_model(model, cfg.model, VARIANT), cfg.inference).eval()
    with torch.no_grad():
        gmap, _ = build_scene_map(net, scene, cfg)
        samples = sample_renders(net, gmap, scene, np.array(frames))
    steps = cfg.train_autoencoder.steps
    sample_figure(samples, f"RNR-Map++, design {design} ({steps} steps), {scene_name}", figure)
    return f"{figure}: frames {frames} of {scene_name}"


if __name__ == "__main__":
    run_study_stage("studies.renderer_design.render_samples", main, __doc__,
                    (("design", {"type": str, "help": "a name of the study's designs"}),
                     *paths("resized", "model", "figure")))
