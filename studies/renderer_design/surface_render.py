"""Renderer-design stage ``surface_render@<design>``: how much of the render's loss is where volume rendering stops
(docs/studies/recon-diagnostics.md, section 13).

For every ``surface_render.stride``-th frame of the first ``surface_render.scenes`` test scenes (by default the
colour-shift probe's frames: 3 scenes, every 20th frame) the design's RNR-Map++ render is set beside two images of
the same rays' *field* colour, without compositing:

* ``field_true``: at the sensor's surface point (the depth back-projected; where the sensor has no depth, the render);
* ``field_rendered``: at the point of the rendered depth.

Each is scored as Table I scores a render (scikit-image PSNR of the whole frame, mean over frames) and against the
frames' mean colour. When ``field_true`` beats the render, the map and the field hold colour that the geometry loses;
``field_rendered`` shows the colour at the point where the render says the surface is. The figure shows
``render_samples``' scene and frames."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import torch

from rnr.config import Config, ConfigError
from rnr.data.store import load_split
from rnr.evaluation.recon import build_scene_map, image_metrics, mean_colour_image
from rnr.inference.fast_encoder import with_inference_precision
from rnr.io.atomic import atomic_write_json
from rnr.mapping.fusion import GlobalMap
from rnr.model import RNRMapModel, load_model
from rnr.rendering import camera_rays, surface_points
from studies.common import paths, run_study_stage, study_file
from studies.renderer_design.design import STUDY, design_config, designs
from studies.renderer_design.render_samples import VARIANT, finish_figure, render_settings

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen, as rnr.reporting.figures does)

IMAGES = ("render", "field_true", "field_rendered")


def surface_settings(study: str = STUDY) -> tuple[list[str], int, int]:
    """``surface_render`` of the study's params: (designs, test scenes, frame stride); a ConfigError if it is malformed
    or names a design the study does not compare."""
    own = study_file(study).get("surface_render")
    if (not isinstance(own, dict) or not isinstance(own.get("designs"), list) or not own["designs"]
            or not isinstance(own.get("scenes"), int) or own["scenes"] < 1
            or not isinstance(own.get("stride"), int) or own["stride"] < 1):
        raise ConfigError(f"studies/{study}/params.yaml: surface_render must hold a non-empty list designs and "
                          "positive integers scenes and stride")
    unknown = [d for d in own["designs"] if d not in designs(study)]
    if unknown:
        raise ConfigError(f"studies/{study}/params.yaml: surface_render.designs {unknown} are not compared")
    return [str(d) for d in own["designs"]], own["scenes"], own["stride"]


def _uint8(rgb: torch.Tensor) -> np.ndarray:
    return (rgb.clamp(0, 1) * 255.0 + 0.5).to(torch.uint8).numpy()


@torch.no_grad()
def field_images(model: RNRMapModel, gmap: GlobalMap, K: np.ndarray, T_wc: np.ndarray,
                 depth_mm: np.ndarray) -> dict[str, np.ndarray]:
    """One view of ``gmap``: ``K`` [3, 3], ``T_wc`` [4, 4], the sensor's ``depth_mm`` uint16 [H, W] (0 = none) ->
    uint8 [H, W, 3] ``render``, ``field_true`` (the field's colour at the sensor's surface points; the render's
    where there is no depth) and ``field_rendered`` (at the rendered depth's points), and ``depth`` float32 [H, W]
    (the rendered z-depth, metres)."""
    H, W = depth_mm.shape
    origins, dirs, z_scale = camera_rays(torch.from_numpy(K.astype(np.float32)),
                                         torch.from_numpy(T_wc.astype(np.float32)), H, W)
    latents, origin, cell = gmap.latents(), gmap.grid.origin_xy, gmap.grid.cell_size
    renderer = model.renderer
    out = renderer.render_rays(latents, origin, cell, origins, dirs, z_scale)
    sensor = torch.from_numpy(depth_mm.astype(np.float32) / 1000.0).reshape(-1)
    at_true = renderer.colour_at(latents, origin, cell, surface_points(origins, dirs, z_scale, sensor))
    at_true = torch.where((sensor > 0)[:, None], at_true, out["rgb"])
    at_rendered = renderer.colour_at(latents, origin, cell, surface_points(origins, dirs, z_scale, out["depth"]))
    return {"render": _uint8(out["rgb"]).reshape(H, W, 3), "field_true": _uint8(at_true).reshape(H, W, 3),
            "field_rendered": _uint8(at_rendered).reshape(H, W, 3), "depth": out["depth"].reshape(H, W).numpy()}


def frame_scores(images: dict[str, np.ndarray], truth: np.ndarray) -> dict[str, float]:
    """PSNR (dB) of each of :data:`IMAGES` and of the frame's mean colour (``oracle``) against ``truth``."""
    scores = {k: image_metrics(images[k], truth)["psnr"] for k in IMAGES}
    scores["oracle"] = image_metrics(mean_colour_image(truth), truth)["psnr"]
    return scores


def summarise(per_frame: list[dict[str, float]]) -> dict[str, float]:
    """Mean PSNR of each image over frames and its margin over the mean colour (``<image>_over_oracle``)."""
    mean = {k: float(np.mean([f[k] for f in per_frame])) for k in (*IMAGES, "oracle")}
    return {**mean, **{f"{k}_over_oracle": mean[k] - mean["oracle"] for k in IMAGES}, "frames": len(per_frame)}


def surface_figure(rows: list[tuple[int, np.ndarray, dict[str, np.ndarray]]], title: str, figure: Path) -> None:
    """Rows (frame, truth, :func:`field_images`): truth, render, the field at the true point, at the rendered depth."""
    fig, ax = plt.subplots(len(rows), 4, figsize=(12, 2.3 * len(rows) + 0.5), squeeze=False)
    names = {"render": "render", "field_true": "field at the true point", "field_rendered": "field at rendered depth"}
    for r, (frame, truth, images) in enumerate(rows):
        scores = frame_scores(images, truth)
        ax[r, 0].imshow(truth)
        ax[r, 0].set_title(f"frame {frame}: ground truth (mean colour {scores['oracle']:.2f} dB)", fontsize=9)
        for c, key in enumerate(IMAGES, start=1):
            ax[r, c].imshow(images[key])
            ax[r, c].set_title(f"{names[key]} {scores[key]:.2f} dB ({scores[key] - scores['oracle']:+.2f})",
                               fontsize=9)
    finish_figure(fig, ax, title, figure)


def main(params: Config, design: str, resized: Path, model: Path, metrics: Path, figure: Path) -> str:
    _, scenes, stride = surface_settings()
    _, figure_scene, figure_frames = render_settings()
    cfg = design_config(params, design, STUDY)
    test = load_split(resized, "test")
    if len(test) < scenes:
        raise ConfigError(f"surface_render.scenes: {scenes} test scenes asked for, {resized} has {len(test)}")
    shown = [s for s in test if s.name == figure_scene]
    if not shown:
        raise ConfigError(f"render_samples.scene: no test scene {figure_scene!r} in {resized}")
    net = with_inference_precision(load_model(model, cfg.model, VARIANT), cfg.inference).eval()
    per_frame, rows = [], []
    scored_names = [s.name for s in test[:scenes]]
    for scene in [*test[:scenes], *([] if figure_scene in scored_names else shown)]:
        gmap, _ = build_scene_map(net, scene, cfg)
        scored = range(0, len(scene), stride) if scene.name in scored_names else []
        pictured = figure_frames if scene.name == figure_scene else []
        for i in sorted(set(scored) | set(pictured)):
            images = field_images(net, gmap, scene.K, scene.poses[i], scene.depth[i])
            if i in scored:
                per_frame.append(frame_scores(images, scene.rgb[i]))
            if i in pictured:
                rows.append((i, scene.rgb[i], images))
    result = {"design": design, "variant": VARIANT.tag, "scenes": scenes, "stride": stride, **summarise(per_frame)}
    atomic_write_json(metrics, result)
    surface_figure(rows, f"RNR-Map++, design {design}: the render against its field's colour at the true point "
                         f"and at the rendered depth, {figure_scene}", figure)
    return (f"{design}: over the mean colour, render {result['render_over_oracle']:+.2f} dB, field at the true point "
            f"{result['field_true_over_oracle']:+.2f} dB, at the rendered depth "
            f"{result['field_rendered_over_oracle']:+.2f} dB ({result['frames']} frames)")


if __name__ == "__main__":
    run_study_stage("studies.renderer_design.surface_render", main, __doc__,
                    (("design", {"type": str, "help": "a name of the study's designs"}),
                     *paths("resized", "model", "metrics", "figure")))
