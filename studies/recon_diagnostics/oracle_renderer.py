"""Diagnostic stage ``oracle_renderer``: the renderer trained and evaluated on oracle latents, with no encoder.

Each training step draws the clips and rays ``train_autoencoder`` draws (:func:`rnr.training.autoencoder.draw_clip`),
builds the clip's map from its context frames as :func:`band_colours.oracle_latents` (per cell and height band: mean
colour and occupancy share, ``oracle_bands`` x 4 = D channels) instead of the encoder's latents, and trains a fresh
renderer of ``model.renderer`` with the autoencoder's loss and optimiser settings, once for each of the study's
``renderer_variants`` (a name -> dotted param changes, e.g. ``train_autoencoder.surface_colour_weight: 1`` (the
field's colour supervised at the sensor's surface points) or ``model.renderer.composite: feature``).  The test
scenes are then rendered from their map frames' oracle latents on Table I's Full frames.
Set beside the trained autoencoders, it tells whether the renderer can decode a map that holds the scene exactly
(renderer failure) or not (encoder failure); the field's colour at each pixel's true point, beside the band table's
colour there, tells whether the colour field or the geometry (where the compositing puts the colour) fails."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rnr.config import Config, ConfigError
from rnr.data.store import load_split
from rnr.evaluation.recon import depth_errors, evaluation_sets, image_metrics, mean_colour_image
from rnr.io.atomic import atomic_write_json, atomic_write_text
from rnr.mapping.registration import backproject_frames, grid_for_scene
from rnr.rendering import MapRenderer, camera_rays
from rnr.training.autoencoder import draw_clip, reconstruction_loss, surface_colour_l1
from rnr.training.schedule import warmup_cosine
from studies.common import paths, run_study_stage, study_file, with_changes
from studies.recon_diagnostics.band_colours import band_table, latent_gain, oracle_latents, pixel_keys
from studies.recon_diagnostics.figures import example_grid

ARGUMENTS = paths("resized", "metrics", "table", "figure")


def train_renderer(cfg: Config, train: list, bands: int, steps: int, label: str) -> tuple[MapRenderer, list, float]:
    """A fresh renderer of ``cfg.model.renderer`` trained ``steps`` steps on oracle latents with
    ``cfg.train_autoencoder``'s loss (its ``surface_colour_weight`` included): (renderer, history, seconds)."""
    mc, tcfg = cfg.model.map, cfg.train_autoencoder
    surface_weight = tcfg.surface_colour_weight
    gain = latent_gain(cfg.model.renderer.latent_rms, 4 * bands)
    torch.manual_seed(cfg.train_seed)
    renderer = MapRenderer(cfg.model.renderer, 4 * bands)
    optimizer = torch.optim.Adam(renderer.parameters(), lr=tcfg.lr)
    history, t0 = [], time.perf_counter()
    for step in tqdm(range(steps), desc=f"oracle-latent renderer {label}", unit="step"):
        draw = draw_clip(train, tcfg, cfg.model, cfg.train_seed, step)
        M = oracle_latents(band_table(draw.scene, draw.context, draw.grid, mc, bands), gain)
        rays = draw.rays
        pred = renderer.render_rays(M, draw.grid.origin_xy, draw.grid.cell_size, rays["origins"], rays["dirs"],
                                    rays["z_scale"], stratified=True, generator=draw.generator, chunk=len(rays["rgb"]))
        loss, stats = reconstruction_loss(pred, rays, tcfg.depth_weight)
        if surface_weight > 0:
            surface = surface_colour_l1(renderer, M, draw.grid, rays, int((rays["depth"] > 0).sum()))
            loss = loss + surface_weight * surface
            stats["l1_surface"] = float(surface.detach())
        for group in optimizer.param_groups:
            group["lr"] = tcfg.lr * warmup_cosine(step, steps, tcfg.warmup_steps, tcfg.lr_final_ratio)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if tcfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(renderer.parameters(), tcfg.grad_clip)
        optimizer.step()
        history.append({"step": step, **stats})
    renderer.eval()
    return renderer, history, time.perf_counter() - t0


def psnr_of(pred: torch.Tensor, target: torch.Tensor) -> float:
    """PSNR [dB] of colours in [0, 1]: ``pred``, ``target`` [N, 3]."""
    return float(-10.0 * torch.log10(((pred.clamp(0, 1) - target) ** 2).mean().clamp_min(1e-10)))


@torch.no_grad()
def at_surface(renderer: MapRenderer, M: torch.Tensor, table, scene, i: int, cfg: Config) -> tuple[dict, np.ndarray]:
    """Frame ``i`` at its true points (sensor depth), over its registered pixels whose (cell, band) the table holds:
    PSNR of the field's colour, of the table's colour and of the frame's mean colour there; and the field's colour
    image (uint8 [H, W, 3], the truth elsewhere)."""
    colour, mask, key = pixel_keys(scene, np.array([i]), table.grid, cfg.model.map, table.bands)
    colour, mask, key = colour[0].reshape(-1, 3), mask[0].reshape(-1), key[0].reshape(-1)
    held = mask & (table.count[key] > 0)
    K = torch.from_numpy(scene.K.astype(np.float32))
    depth = torch.from_numpy(scene.depth[i].astype(np.float32) / 1000.0)
    points = backproject_frames(depth[None], K, torch.from_numpy(scene.poses[i].astype(np.float32))[None])[0]
    field = renderer.colour_at(M, table.grid.origin_xy, table.grid.cell_size, points.reshape(-1, 3)[held])
    target = colour[held]
    image = colour.clone()
    image[held] = field.clamp(0, 1)
    h, w = scene.depth.shape[1:]
    return ({"field_at_surface_psnr": psnr_of(field, target),
             "table_at_surface_psnr": psnr_of(table.mean[key[held]], target),
             "oracle_at_surface_psnr": psnr_of(target.mean(0, keepdim=True).expand_as(target), target),
             "surface_share": float(held.float().mean())},
            (image.reshape(h, w, 3).numpy() * 255.0 + 0.5).astype(np.uint8))


PROFILE_OFFSETS_M = np.round(np.linspace(-0.6, 0.4, 26), 3)
"""Distances along a ray from the sensor's surface point (negative: in front of it) at which the density is probed."""
PROFILE_RAYS = 400
"""Rays per frame (valid pixels, drawn with the frame index as seed) of the density profile."""


@torch.no_grad()
def density_profile(renderer: MapRenderer, M: torch.Tensor, grid, scene, i: int) -> np.ndarray:
    """The field's density [PROFILE_RAYS', len(PROFILE_OFFSETS_M)] (1 / m) on rays through up to ``PROFILE_RAYS``
    valid pixels of frame ``i``, at ``PROFILE_OFFSETS_M`` from each pixel's true surface point along its ray: where
    the field puts the wall against where the sensor saw it."""
    K = torch.from_numpy(scene.K.astype(np.float32))
    h, w = scene.depth.shape[1:]
    origins, dirs, z_scale = camera_rays(K, torch.from_numpy(scene.poses[i].astype(np.float32)), h, w)
    depth = torch.from_numpy(scene.depth[i].reshape(-1).astype(np.float32) / 1000.0)
    valid = torch.nonzero(depth > 0)[:, 0]
    pick = valid[torch.randperm(len(valid), generator=torch.Generator().manual_seed(i))[:PROFILE_RAYS]]
    distance = depth[pick] / z_scale[pick]
    t = distance[:, None] + torch.from_numpy(PROFILE_OFFSETS_M.astype(np.float32))[None]
    points = (origins[pick, None] + t[..., None] * dirs[pick, None]).reshape(-1, 3)
    origin = torch.as_tensor(grid.origin_xy, dtype=points.dtype)
    latent = renderer.field_latent(M, origin, grid.cell_size, points[:, :2])
    sigma = renderer.field(latent, (points[:, :2] - origin) / grid.cell_size, points[:, 2])[0]
    return sigma.view(len(pick), -1).numpy()


def evaluate(renderer: MapRenderer, cfg: Config, resized: Path, bands: int, label: str) -> tuple[dict, list]:
    """Table I's Full frames rendered from oracle latents: mean metrics and the figure's example rows."""
    mc, gain = cfg.model.map, latent_gain(cfg.model.renderer.latent_rms, 4 * bands)
    rows, examples, profiles, signed = [], [], [], []
    for s, scene in enumerate(load_split(resized, "test")):
        grid = grid_for_scene(scene.poses, mc)
        table = band_table(scene, np.asarray(scene.map_frames), grid, mc, bands)
        M = oracle_latents(table, gain)
        K = torch.from_numpy(scene.K.astype(np.float32))
        h, w = scene.depth.shape[1:]
        for i in evaluation_sets(scene, cfg.eval_recon.full_stride, 0)["full"]:
            rgb, depth = renderer.render_image(M, grid.origin_xy, grid.cell_size, K,
                                               torch.from_numpy(scene.poses[i].astype(np.float32)), h, w)
            pred = (rgb.clamp(0, 1) * 255.0 + 0.5).to(torch.uint8).numpy()
            flat = mean_colour_image(scene.rgb[i])
            surface, surface_image = at_surface(renderer, M, table, scene, int(i), cfg)
            profiles.append(density_profile(renderer, M, grid, scene, int(i)))
            valid = scene.depth[i] > 0
            signed.append(depth.numpy()[valid] - scene.depth[i][valid] / 1000.0)
            rows.append({"psnr": image_metrics(pred, scene.rgb[i])["psnr"],
                         "oracle_psnr": image_metrics(flat, scene.rgb[i])["psnr"],
                         **depth_errors(depth.numpy(), scene.depth[i]), **surface})
            if s < 3 and i == 40:
                examples.append({"label": f"{scene.name}, {label}", "gt": scene.rgb[i], "flat": flat, "pred": pred,
                                 "surface": surface_image, "sensor_depth": scene.depth[i] / 1000.0,
                                 "pred_depth": depth.numpy()})
    full = {k: float(np.nanmean([r[k] for r in rows])) for k in rows[0]}
    full["psnr_over_oracle"] = full["psnr"] - full["oracle_psnr"]
    full["frames"] = len(rows)
    full["depth_signed_median_m"] = float(np.median(np.concatenate(signed)))
    full["density_profile"] = {"offsets_m": PROFILE_OFFSETS_M.tolist(),
                               "median_per_m": np.round(np.median(np.concatenate(profiles), axis=0), 3).tolist()}
    return full, examples


def renderer_variants(own: dict) -> dict[str, dict]:
    """The study's ``renderer_variants``: a non-empty mapping name -> mapping of dotted param changes."""
    variants = own.get("renderer_variants")
    if not isinstance(variants, dict) or not variants or not all(
            isinstance(v, dict) or v is None for v in variants.values()):
        raise ConfigError("studies/recon_diagnostics/params.yaml: renderer_variants must map names to mappings "
                          "of dotted param changes (e.g. {feature: {model.renderer.composite: feature}})")
    return {str(name): dict(changes or {}) for name, changes in variants.items()}


def rising_edge(profile: dict, share: float = 0.1) -> float:
    """The first offset (m from the true surface) at which the median density exceeds ``share`` of its peak."""
    density = np.asarray(profile["median_per_m"])
    return float(np.asarray(profile["offsets_m"])[int(np.argmax(density > share * density.max()))])


def results_table(runs: dict) -> str:
    """The markdown table of the variants' Full-frame results (written beside the metrics)."""
    lines = ["| renderer on oracle latents | changes | render | over mean colour | depth abs | depth signed median "
             "| density above 10 % of its peak from | field at true points | band table there | mean colour there "
             "| train s |", "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|"]
    for name, run in runs.items():
        f = run["full"]
        changes = ", ".join(f"`{k}: {v}`" for k, v in run["changes"].items()) or "the paper's (defaults)"
        profile = f.get("density_profile")
        onset = "" if profile is None else f"{rising_edge(profile):+.2f} m"
        signed = "" if "depth_signed_median_m" not in f else f"{f['depth_signed_median_m']:+.3f} m"
        lines.append(f"| {name} | {changes} | {f['psnr']:.2f} dB | {f['psnr_over_oracle']:+.2f} | "
                     f"{f['depth_abs_m']:.3f} m | {signed} | {onset} | {f['field_at_surface_psnr']:.2f} dB | "
                     f"{f['table_at_surface_psnr']:.2f} dB | {f['oracle_at_surface_psnr']:.2f} dB | "
                     f"{run['seconds']:.0f} |")
    return "\n".join(lines) + "\n"


def main(cfg: Config, resized: Path, metrics: Path, table: Path, figure: Path) -> str:
    own = study_file("recon_diagnostics")
    bands, steps = int(own["oracle_bands"]), int(own["renderer_steps"])
    variants = renderer_variants(own)
    train = load_split(resized, "train")
    runs, examples, lines = {}, [], []
    for name, changes in variants.items():
        vcfg = with_changes(cfg, changes)
        renderer, history, seconds = train_renderer(vcfg, train, bands, steps, name)
        full, rows = evaluate(renderer, vcfg, resized, bands, name)
        tail = history[-max(1, len(history) // 10):]
        runs[name] = {"changes": changes, "seconds": round(seconds, 1), "full": full,
                      "final_batch": {k: float(np.mean([h[k] for h in tail])) for k in ("l1_rgb", "l1_depth", "psnr")},
                      "history": history}
        examples += rows
        lines.append(f"{name}: Full {full['psnr']:.2f} dB ({full['psnr_over_oracle']:+.2f} over the mean colour), "
                     f"field at the sensor's points {full['field_at_surface_psnr']:.2f} dB, "
                     f"depth {full['depth_abs_m']:.3f} m")
    atomic_write_json(metrics, {"bands": bands, "steps": steps, "renderers": runs})
    atomic_write_text(table, results_table(runs))
    example_grid(sorted(examples, key=lambda row: row["label"]), figure,
                 f"Renderers trained {steps} steps on oracle latents ({bands} height bands), test scenes")
    frames = int(next(iter(runs.values()))["full"]["frames"])
    return f"{steps} steps each, {frames} Full frames; " + "; ".join(lines)


if __name__ == "__main__":
    run_study_stage("studies.recon_diagnostics.oracle_renderer", main, __doc__, ARGUMENTS)
