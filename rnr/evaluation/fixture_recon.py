"""Table I on a real RGB-D scene: autoencoders trained on the synthetic scenes, applied to an unseen real one.

The real scene is the fixture (``../shared/fixtures``: 50 SUN3D frames in ScanNet's export layout), which lives
outside the repository, so this is a script (``scripts/eval_fixture_recon.py``), not a stage.  The scene is
resized like the ``resize`` stage does (gravity estimated: SUN3D is not z-up); each variant's map is built from
its uniformly sampled 10 % frames (:func:`rnr.evaluation.recon.build_scene_map`) and every frame is rendered at
its pose: *Seen* are the map frames, *Unseen* the rest, *Full* all of them.  ``map_gain_db``: Full PSNR minus
that of the same renderer on a map with all latents zero (how much of the render comes from the map).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rnr.config import Config
from rnr.data.prepare import scene_entry
from rnr.data.resize import resize_scene
from rnr.data.scannet import open_scene
from rnr.data.store import SceneFrames, load_scene
from rnr.evaluation.recon import LpipsMetric, build_scene_map, image_metrics, render_frame
from rnr.mapping import GlobalMap
from rnr.model import RNRMapModel

SETS = ("seen", "unseen", "full")
SAMPLE_FRAMES = 4


def load_real_scene(root: Path, name: str, cfg: Config) -> tuple[SceneFrames, dict[str, Any]]:
    """Scene ``name`` of a ScanNet-layout folder ``root`` (export or ``.sens``), resized as the ``resize`` stage
    resizes (up axis estimated), and its index entry (frames, gravity, ...)."""
    entry = scene_entry(open_scene(root, name), root, 0, False)
    with tempfile.TemporaryDirectory() as tmp:
        info = resize_scene(entry, "auto", cfg.resize, Path(tmp) / "scene.npz")
        scene = load_scene(Path(tmp) / "scene.npz")
    return scene, info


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
