"""Maps of the test scenes and their rendering quality (the paper's Table I).

* :func:`build_scene_map`: a scene's global map from its uniformly sampled map frames (10 %),
  one frame at a time as a robot would, timing F_reg (encoder + projection) per frame.
* :func:`evaluate_scene`: render the *Seen* frames (the map frames) and the *Full* set (every
  ``full_stride``-th frame, seen or not) at their poses; PSNR and SSIM from scikit-image on
  uint8 images, LPIPS when the official ``lpips`` package and its weights load offline.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.mapping import GlobalMap, grid_for_scene, logit_spread, mean_spread, register_frames
from rnr.model import RNRMapModel, frames_to_tensors


@torch.no_grad()
def build_scene_map(model: RNRMapModel, scene: SceneFrames, cfg: Config) -> tuple[GlobalMap, dict[str, Any]]:
    """The global map of ``scene`` from its map frames, F_reg timings (ms per frame) and, for a
    weighted encoder, its mean ``logit_std`` / ``logit_saturated`` (:func:`rnr.mapping.logit_spread`)."""
    grid = grid_for_scene(scene.poses, cfg.model.map)
    gmap = GlobalMap.empty(grid, cfg.model.map, cfg.model.encoder.latent_dim,
                           weight=model.variant.weight, pe=model.variant.pe)
    K = torch.from_numpy(scene.K.astype(np.float32))
    times, empty, spreads = [], 0, []
    for i in scene.map_frames:
        rgb, depth, pose = frames_to_tensors(scene, np.array([i]))
        t0 = time.perf_counter()
        local = register_frames(model.encoder, rgb, depth, K, pose, grid, cfg.model.map)
        gmap.add(local.S, local.N)
        times.append((time.perf_counter() - t0) * 1000.0)
        empty += int(local.count.sum() == 0)
        if local.logits is not None and int(local.count.sum()):
            spreads.append(logit_spread(local.logits, local.mask, model.encoder.logit_bound))
    stats = {"map_frames": len(scene.map_frames), "empty_frames": empty,
             "freg_ms_median": float(np.median(times)), "observed_cells": int((gmap.N > 0).sum())}
    stats.update(mean_spread(spreads))  # the weight head: logit spread per frame, and the share at the bound
    return gmap, stats


@torch.no_grad()
def render_frame(model: RNRMapModel, gmap: GlobalMap, scene: SceneFrames, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Render frame ``i`` of ``scene`` from the map: (rgb uint8 [H, W, 3], z-depth metres [H, W])."""
    h, w = scene.depth.shape[1:]
    rgb, depth = model.renderer.render_image(gmap.latents(), gmap.grid.origin_xy, gmap.grid.cell_size,
                                             torch.from_numpy(scene.K.astype(np.float32)),
                                             torch.from_numpy(scene.poses[i].astype(np.float32)), h, w)
    return (rgb.clamp(0, 1) * 255.0 + 0.5).to(torch.uint8).numpy(), depth.numpy()


def sample_renders(model: RNRMapModel, gmap: GlobalMap, scene: SceneFrames,
                   frames: np.ndarray) -> dict[str, np.ndarray]:
    """What Table I's figures show of ``frames`` [S]: ``gt`` / ``pred`` / ``oracle`` uint8 [S, H, W, 3] (the truth,
    the render, the frame painted with its mean colour), ``depth`` float32 [S, H, W] the rendered z-depth (m) and
    ``gt_depth`` uint16 [S, H, W] the sensor's (mm, 0 = invalid)."""
    frames = np.asarray(frames, dtype=np.int64)
    renders = [render_frame(model, gmap, scene, int(i)) for i in frames]
    return {"frames": frames, "gt": scene.rgb[frames], "pred": np.stack([r[0] for r in renders]),
            "oracle": np.stack([mean_colour_image(scene.rgb[i]) for i in frames]),
            "depth": np.stack([r[1] for r in renders]).astype(np.float32), "gt_depth": scene.depth[frames]}


def mean_colour_image(target: np.ndarray) -> np.ndarray:
    """The trivial baseline of Table I: uint8 [H, W, 3] ``target`` painted with its own mean colour (an
    oracle: it knows the frame's average). A render that does not beat it carries no more of the scene than
    one colour per frame."""
    mean = target.reshape(-1, 3).astype(np.float64).mean(0)
    return np.broadcast_to(np.round(mean).astype(np.uint8), target.shape).copy()


def depth_errors(pred_m: np.ndarray, sensor_mm: np.ndarray) -> dict[str, float]:
    """Rendered z-depth ``pred_m`` [H, W] (metres) against the sensor's ``sensor_mm`` [H, W] (uint16 mm, 0 =
    invalid) over the valid pixels: mean absolute error (m) and mean absolute relative error; NaN without any."""
    valid = sensor_mm > 0
    if not valid.any():
        return {"depth_abs_m": float("nan"), "depth_abs_rel": float("nan")}
    truth = sensor_mm[valid].astype(np.float64) / 1000.0
    err = np.abs(pred_m[valid].astype(np.float64) - truth)
    return {"depth_abs_m": float(err.mean()), "depth_abs_rel": float((err / truth).mean())}


def image_metrics(pred: np.ndarray, target: np.ndarray) -> dict[str, float]:
    """PSNR [dB] and SSIM of uint8 [H, W, 3] images (scikit-image, data range 255)."""
    return {"psnr": float(peak_signal_noise_ratio(target, pred, data_range=255)),
            "ssim": float(structural_similarity(target, pred, channel_axis=2, data_range=255))}


class LpipsMetric:
    """LPIPS (AlexNet) from the official ``lpips`` package, when it and its weights load offline.

    When they cannot be loaded, :attr:`available` is False and :attr:`reason` says why; no
    stand-in network is ever used.
    """

    def __init__(self, enabled: bool):
        self.model = None
        self.reason = "disabled by eval_recon.lpips: false"
        if not enabled:
            return
        try:
            import lpips  # optional extra: pip install lpips

            self.model = lpips.LPIPS(net="alex", verbose=False).eval()
            self.reason = ""
        except ImportError:
            self.reason = "the lpips package is not installed (pip install 'rnr[lpips]')"
        except Exception as err:  # the backbone weights are fetched from the internet on first use
            self.reason = f"lpips could not load its weights offline ({type(err).__name__}: {err})"[:300]

    @property
    def available(self) -> bool:
        return self.model is not None

    @torch.no_grad()
    def __call__(self, pred: np.ndarray, target: np.ndarray) -> float:
        def prep(x: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(x).permute(2, 0, 1)[None].float() / 127.5 - 1.0

        return float(self.model(prep(pred), prep(target)))


def full_frames_stride(frames: int, full_frames: int) -> int:
    """The largest stride s such that every s-th of ``frames`` frames gives at least ``full_frames`` of them (1:
    every frame, when the scene has no more than ``full_frames``): a real scene's Full set (``eval_real``)."""
    return max(1, frames // full_frames)


def evaluation_sets(scene: SceneFrames, full_stride: int, max_seen: int) -> dict[str, np.ndarray]:
    """Frame indices of the Seen (map) frames and of the strided Full set."""
    seen = np.asarray(scene.map_frames)
    if max_seen and len(seen) > max_seen:
        seen = seen[np.linspace(0, len(seen) - 1, max_seen).round().astype(int)]
    return {"seen": seen, "full": np.arange(0, len(scene), full_stride)}


def evaluate_scene(model: RNRMapModel, gmap: GlobalMap, scene: SceneFrames, cfg: Config,
                   lpips_metric: LpipsMetric) -> dict[str, Any]:
    """Per-set means of one scene: PSNR / SSIM (/ LPIPS) of the renders, the same of each frame painted with its
    own mean colour (``oracle_psnr``, ``oracle_ssim``; :func:`mean_colour_image`), ``psnr_over_oracle`` (dB, the
    renders' minus the oracle's on the same frames) and the rendered depth's error against the sensor's
    (:func:`depth_errors`, frames without valid depth left out of those two)."""
    out: dict[str, Any] = {}
    cache: dict[int, dict[str, float]] = {}
    for name, indices in evaluation_sets(scene, cfg.eval_recon.full_stride, cfg.eval_recon.max_seen).items():
        rows = []
        for i in indices:
            i = int(i)
            if i not in cache:
                pred, depth = render_frame(model, gmap, scene, i)
                row = image_metrics(pred, scene.rgb[i])
                if lpips_metric.available:
                    row["lpips"] = lpips_metric(pred, scene.rgb[i])
                oracle = image_metrics(mean_colour_image(scene.rgb[i]), scene.rgb[i])
                row |= {"oracle_psnr": oracle["psnr"], "oracle_ssim": oracle["ssim"]}
                row |= depth_errors(depth, scene.depth[i])
                cache[i] = row
            rows.append(cache[i])
        out[name] = {k: _mean_of_valid([r[k] for r in rows]) for k in rows[0]}
        out[name]["psnr_over_oracle"] = out[name]["psnr"] - out[name]["oracle_psnr"]
        out[name]["frames"] = len(rows)
    out["full"]["stride"] = cfg.eval_recon.full_stride
    out["full"]["map_gain_db"] = out["full"]["psnr"] - blank_map_psnr(model, gmap, scene, cfg)
    return out


def _mean_of_valid(values: list[float]) -> float:
    """Mean over the values that are not NaN (a frame without valid depth has NaN depth errors); NaN when all are."""
    valid = [v for v in values if not np.isnan(v)]
    return float(np.mean(valid)) if valid else float("nan")


def blank_map_psnr(model: RNRMapModel, gmap: GlobalMap, scene: SceneFrames, cfg: Config) -> float:
    """Mean PSNR of the Full set rendered from a map whose latents are all zero.

    The gap to the real map's PSNR (``map_gain_db``) says how much of the rendering comes from the
    map at all, rather than from what the renderer learned about rooms in general.
    """
    blank = GlobalMap(gmap.grid, gmap.cfg, gmap.weight, gmap.pe, torch.zeros_like(gmap.S), gmap.N)
    indices = evaluation_sets(scene, cfg.eval_recon.full_stride, cfg.eval_recon.max_seen)["full"]
    return float(np.mean([image_metrics(render_frame(model, blank, scene, int(i))[0], scene.rgb[i])["psnr"]
                          for i in indices]))
