"""Diagnostic stage ``oracle_renderer``: the renderer trained and evaluated on oracle latents, with no encoder.

Each training step draws the clips and rays ``train_autoencoder`` draws (:func:`rnr.training.autoencoder.draw_clip`),
builds the clip's map from its context frames as :func:`band_colours.oracle_latents` (per cell and height band: mean
colour and occupancy share, ``oracle_bands`` x 4 = D channels) instead of the encoder's latents, and trains a fresh
renderer of ``model.renderer`` with the autoencoder's loss and optimiser settings.  The test scenes are then rendered
from their map frames' oracle latents on Table I's Full frames.  Set beside the trained autoencoders, it tells
whether the renderer can decode a map that holds the scene exactly (renderer failure) or not (encoder failure)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rnr.config import Config
from rnr.data.store import load_split
from rnr.evaluation.recon import depth_errors, evaluation_sets, image_metrics, mean_colour_image
from rnr.io.atomic import atomic_write_json
from rnr.mapping.registration import grid_for_scene
from rnr.rendering import MapRenderer
from rnr.training.autoencoder import draw_clip, reconstruction_loss
from rnr.training.schedule import warmup_cosine
from studies.common import paths, run_study_stage, study_file
from studies.recon_diagnostics.band_colours import band_table, latent_gain, oracle_latents
from studies.recon_diagnostics.figures import example_grid

ARGUMENTS = paths("resized", "metrics", "figure")


def main(cfg: Config, resized: Path, metrics: Path, figure: Path) -> str:
    own = study_file("recon_diagnostics")
    bands, steps, mc, tcfg = int(own["oracle_bands"]), int(own["renderer_steps"]), cfg.model.map, cfg.train_autoencoder
    dim = 4 * bands
    gain = latent_gain(cfg.model.renderer.latent_rms, dim)
    torch.manual_seed(cfg.train_seed)
    renderer = MapRenderer(cfg.model.renderer, dim)
    optimizer = torch.optim.Adam(renderer.parameters(), lr=tcfg.lr)
    train = load_split(resized, "train")
    history, t0 = [], time.perf_counter()
    for step in tqdm(range(steps), desc="oracle-latent renderer", unit="step"):
        draw = draw_clip(train, tcfg, cfg.model, cfg.train_seed, step)
        M = oracle_latents(band_table(draw.scene, draw.context, draw.grid, mc, bands), gain)
        rays = draw.rays
        pred = renderer.render_rays(M, draw.grid.origin_xy, draw.grid.cell_size, rays["origins"], rays["dirs"],
                                    rays["z_scale"], stratified=True, generator=draw.generator, chunk=len(rays["rgb"]))
        loss, stats = reconstruction_loss(pred, rays, tcfg.depth_weight)
        for group in optimizer.param_groups:
            group["lr"] = tcfg.lr * warmup_cosine(step, steps, tcfg.warmup_steps, tcfg.lr_final_ratio)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if tcfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(renderer.parameters(), tcfg.grad_clip)
        optimizer.step()
        history.append({"step": step, **stats})
    seconds = time.perf_counter() - t0
    rows, examples = [], []
    renderer.eval()
    for s, scene in enumerate(load_split(resized, "test")):
        grid = grid_for_scene(scene.poses, mc)
        M = oracle_latents(band_table(scene, np.asarray(scene.map_frames), grid, mc, bands), gain)
        K = torch.from_numpy(scene.K.astype(np.float32))
        h, w = scene.depth.shape[1:]
        for i in evaluation_sets(scene, cfg.eval_recon.full_stride, 0)["full"]:
            rgb, depth = renderer.render_image(M, grid.origin_xy, grid.cell_size, K,
                                               torch.from_numpy(scene.poses[i].astype(np.float32)), h, w)
            pred = (rgb.clamp(0, 1) * 255.0 + 0.5).to(torch.uint8).numpy()
            flat = mean_colour_image(scene.rgb[i])
            rows.append({"psnr": image_metrics(pred, scene.rgb[i])["psnr"],
                         "oracle_psnr": image_metrics(flat, scene.rgb[i])["psnr"],
                         **depth_errors(depth.numpy(), scene.depth[i])})
            if s < 3 and i == 40:
                examples.append({"label": scene.name, "gt": scene.rgb[i], "flat": flat, "pred": pred,
                                 "sensor_depth": scene.depth[i] / 1000.0, "pred_depth": depth.numpy()})
    full = {k: float(np.nanmean([r[k] for r in rows])) for k in rows[0]}
    full["psnr_over_oracle"] = full["psnr"] - full["oracle_psnr"]
    full["frames"] = len(rows)
    tail = history[-max(1, len(history) // 10):]
    out = {"bands": bands, "steps": steps, "seconds": round(seconds, 1), "full": full,
           "final_batch": {k: float(np.mean([h[k] for h in tail])) for k in ("l1_rgb", "l1_depth", "psnr")},
           "history": history}
    atomic_write_json(metrics, out)
    example_grid(examples, figure,
                 f"Renderer trained {steps} steps on oracle latents ({bands} height bands), test scenes")
    return (f"{steps} steps in {seconds:.0f} s; test Full {full['psnr']:.2f} dB ({full['psnr_over_oracle']:+.2f} over "
            f"the mean colour), depth error {full['depth_abs_m']:.3f} m on {len(rows)} frames")


if __name__ == "__main__":
    run_study_stage("studies.recon_diagnostics.oracle_renderer", main, __doc__, ARGUMENTS)
