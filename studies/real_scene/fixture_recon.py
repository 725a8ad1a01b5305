"""Table I on a real RGB-D scene: autoencoders trained on the synthetic scenes, applied to an unseen real one.

The real scene is the fixture (:func:`studies.real_scene.scene.load_real_scene`).  :func:`recon_on_scene` builds
each variant's map from its uniformly sampled 10 % frames (:func:`rnr.evaluation.recon.build_scene_map`) and renders
every frame at its pose: *Seen* are the map frames, *Unseen* the rest, *Full* all of them.  ``map_gain_db``: Full
PSNR minus that of the same renderer on a map with all latents zero (how much of the render comes from the map).
:func:`fixture_recon_markdown` and :func:`plot_fixture_samples` are its table and figure.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.evaluation.recon import LpipsMetric, build_scene_map, image_metrics, render_frame
from rnr.mapping import GlobalMap
from rnr.model import RNRMapModel
from rnr.reporting.recon_table import VARIANT_LABELS, VARIANT_ORDER, plot_recon_samples

SETS = ("seen", "unseen", "full")
SAMPLE_FRAMES = 4


@torch.no_grad()
def recon_on_scene(model: RNRMapModel, scene: SceneFrames, cfg: Config, lpips_metric: LpipsMetric) -> dict[str, Any]:
    """PSNR / SSIM (/ LPIPS) of every frame of ``scene`` rendered from its map, as means over the Seen, Unseen and
    Full sets, the map's statistics (``map``: observed cells, F_reg ms, logit spread), ``full.map_gain_db``, and
    ``samples`` (ground truth and renders of :data:`SAMPLE_FRAMES` unseen frames, uint8 [S, H, W, 3])."""
    gmap, stats = build_scene_map(model, scene, cfg)
    blank = GlobalMap(gmap.grid, gmap.cfg, gmap.weight, gmap.pe, torch.zeros_like(gmap.S), gmap.N)
    seen = {int(i) for i in scene.map_frames}
    rows, blank_psnr, renders = [], [], {}
    for i in range(len(scene)):
        pred, _ = render_frame(model, gmap, scene, i)
        row = image_metrics(pred, scene.rgb[i])
        if lpips_metric.available:
            row["lpips"] = lpips_metric(pred, scene.rgb[i])
        rows.append(row)
        blank_psnr.append(image_metrics(render_frame(model, blank, scene, i)[0], scene.rgb[i])["psnr"])
        renders[i] = pred
    members = {"seen": sorted(seen), "unseen": [i for i in range(len(scene)) if i not in seen],
               "full": list(range(len(scene)))}
    out: dict[str, Any] = {}
    for name in SETS:
        idx = members[name]
        out[name] = {k: float(np.mean([rows[i][k] for i in idx])) for k in rows[0]} if idx else {}
        out[name]["frames"] = len(idx)
    out["full"]["map_gain_db"] = out["full"]["psnr"] - float(np.mean(blank_psnr))
    out["map"] = stats
    unseen = members["unseen"] or members["full"]
    pick = [unseen[k] for k in np.linspace(0, len(unseen) - 1, min(SAMPLE_FRAMES, len(unseen))).round().astype(int)]
    out["samples"] = {"frames": np.array(pick), "gt": scene.rgb[pick], "pred": np.stack([renders[i] for i in pick])}
    return out


def _f(value: float | None, digits: int) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def fixture_recon_markdown(results: dict[str, dict[str, Any]], synthetic_full_psnr: dict[str, float] | None = None,
                           lpips_reason: str = "") -> str:
    """One row per variant (Table I's order) of ``results`` (tag -> :func:`recon_on_scene`'s output without
    samples): PSNR and SSIM on the Seen, Unseen and Full frames, the map gain and the observed cells; the Full
    PSNR on the synthetic test scenes beside them when ``synthetic_full_psnr`` (tag -> dB) is given."""
    synthetic = synthetic_full_psnr or {}
    head = ["Weight", "PE", "Seen PSNR", "Seen SSIM", "Unseen PSNR", "Unseen SSIM", "Full PSNR", "Full SSIM",
            "map gain (dB)", "observed cells"] + (["Full PSNR, synthetic test scenes"] if synthetic else [])
    rows = ["| " + " | ".join(head) + " |", "|:-:|:-:|" + "--:|" * (len(head) - 2)]
    for tag in (t for t in VARIANT_ORDER if t in results):
        r = results[tag]
        weight, pe = (flag == "true" for flag in tag.split("_"))
        cells = ["✓" if weight else "✗", "✓" if pe else "✗"]
        for s in ("seen", "unseen", "full"):
            cells += [_f(r[s].get("psnr"), 2), _f(r[s].get("ssim"), 3)]
        cells += [f"{r['full']['map_gain_db']:+.2f}", str(r["map"]["observed_cells"])]
        if synthetic:
            cells.append(_f(synthetic.get(tag), 2))
        rows.append("| " + " | ".join(cells) + " |")
    any_r = next(iter(results.values()))
    note = (f"Frames: {any_r['seen']['frames']} Seen (the map's 10 %), {any_r['unseen']['frames']} Unseen, "
            f"{any_r['full']['frames']} Full. Map gain: Full PSNR minus the same renderer's on a map of zero latents.")
    if lpips_reason:
        note += f" LPIPS n/a: {lpips_reason}."
    return "\n".join(rows) + "\n\n" + note + "\n"


def plot_fixture_samples(samples: dict[str, dict[str, Any]], path) -> None:
    """Ground truth beside RNR-Map's and RNR-Map++'s renders of unseen frames of the real scene."""
    plot_recon_samples(samples, path, {t: VARIANT_LABELS[t] for t in samples},
                       suptitle="Renders of unseen frames of the real scene (models trained on the synthetic scenes)")
