"""Training RNR-Map++ as an autoencoder: encoder -> registered map -> renderer -> the images again.

Each step draws a clip of ``clip_frames`` frames ``clip_stride`` apart from one training scene.
Every ``context_every``-th frame is a *context* frame: the encoder registers it into a map (F_reg,
eqs. 4 and 7, with gradients).  The renderer, conditioned on that map, renders random rays of
the context frames (*seen*) and of the other clip frames (*unseen*), half each, and the loss is
L1 colour + ``depth_weight`` x L1 z-depth (depth only where the sensor measured it).  Adam.

A step may hold ``clips_per_step`` clips (the loss is their mean).  Randomness comes from
``(seed, step, clip)`` only (:func:`rnr.training.checkpoint.step_rng`), so a run killed and
resumed from its last checkpoint ends exactly where an uninterrupted run ends, and the processes
of a ``torchrun`` launch (:mod:`rnr.training.distributed`) each draw the whole step and train on
their share of its clips and rays: 1 or N processes compute the same step.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from rnr.config import (
    Config,
    DataConfig,
    ModelConfig,
    SyntheticConfig,
    TrainAutoencoderConfig,
    to_dict,
)
from rnr.data.store import SceneFrames
from rnr.mapping import (
    MapGrid,
    grid_for_scene,
    height_r2,
    logit_spread,
    mean_spread,
)
from rnr.mapping.colour_probe import colour_r2, colour_share
from rnr.model import RNRMapModel, Variant, frames_to_tensors, save_model
from rnr.rendering import MapRenderer, camera_rays, surface_points
from rnr.training.checkpoint import checkpoint_lock, restore, resumable_checkpoint, save_checkpoint, step_rng
from rnr.training.distributed import DistContext, all_reduce_sum, barrier, shard_clips
from rnr.training.photometric import apply_colour, camera_input, draw_response
from rnr.training.schedule import warmup_cosine


def sample_clip(n_frames: int, cfg: TrainAutoencoderConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(context indices, unseen indices) of a clip drawn from a scene of ``n_frames`` frames."""
    stride = cfg.clip_stride
    span = (cfg.clip_frames - 1) * stride
    if span >= n_frames:  # a short scene: squeeze the clip
        stride = max(1, (n_frames - 1) // (cfg.clip_frames - 1))
        span = (cfg.clip_frames - 1) * stride
    start = int(rng.integers(0, max(1, n_frames - span)))
    clip = np.minimum(start + stride * np.arange(cfg.clip_frames), n_frames - 1)
    is_context = (np.arange(cfg.clip_frames) % cfg.context_every) == 0
    return clip[is_context], clip[~is_context]


def sample_rays(scene: SceneFrames, frames: np.ndarray, n: int, rng: np.random.Generator,
                dtype: torch.dtype = torch.float32) -> dict[str, torch.Tensor]:
    """``n`` random pixels spread over ``frames``: rays (origins, dirs [n, 3], z_scale [n]) and targets."""
    h, w = scene.depth.shape[1:]
    which = rng.integers(0, len(frames), n)
    pixels = rng.integers(0, h * w, n)
    origins, dirs, z_scale = [], [], []
    for k, f in enumerate(frames):
        sel = torch.from_numpy(pixels[which == k])
        if len(sel) == 0:
            continue
        o, d, z = camera_rays(torch.from_numpy(scene.K).to(dtype), torch.from_numpy(scene.poses[f]).to(dtype),
                              h, w, sel)
        origins.append(o)
        dirs.append(d)
        z_scale.append(z)
    order = np.concatenate([np.flatnonzero(which == k) for k in range(len(frames))])
    frame_of = frames[which[order]]
    pix = pixels[order]
    rgb = torch.from_numpy(scene.rgb[frame_of, pix // w, pix % w].astype(np.float32) / 255.0)
    depth = torch.from_numpy(scene.depth[frame_of, pix // w, pix % w].astype(np.float32) / 1000.0)
    return {"origins": torch.cat(origins), "dirs": torch.cat(dirs), "z_scale": torch.cat(z_scale),
            "rgb": rgb, "depth": depth}


def clip_grid(poses: np.ndarray, cfg: ModelConfig, rng: np.random.Generator) -> MapGrid:
    """The scene grid around a clip's cameras, shifted by a random whole number of cells."""
    grid = grid_for_scene(poses, cfg.map)
    shift = rng.integers(-4, 5, 2) * grid.cell_size
    return MapGrid(origin_xy=(grid.origin_xy[0] + float(shift[0]), grid.origin_xy[1] + float(shift[1])),
                   size=grid.size, cell_size=grid.cell_size)


def reconstruction_loss(pred: dict[str, torch.Tensor], rays: dict[str, torch.Tensor],
                        depth_weight: float) -> tuple[torch.Tensor, dict[str, float]]:
    """L1 colour + depth_weight * L1 z-depth over rays with measured depth; also the batch PSNR."""
    l1_rgb = (pred["rgb"] - rays["rgb"]).abs().mean()
    valid = rays["depth"] > 0
    l1_depth = (pred["depth"][valid] - rays["depth"][valid]).abs().mean() if valid.any() else pred["depth"].sum() * 0
    loss = l1_rgb + depth_weight * l1_depth
    mse = float(((pred["rgb"].detach() - rays["rgb"]) ** 2).mean())
    return loss, {"loss": float(loss.detach()), "l1_rgb": float(l1_rgb.detach()), "l1_depth": float(l1_depth.detach()),
                  "psnr": -10.0 * math.log10(max(mse, 1e-10))}


@dataclass
class ClipDraw:
    """Everything one clip of a step draws: the scene, its context / unseen frame indices, the shifted
    grid, all ``cfg.rays`` rays (``sample_rays`` keys, CPU) and the generator of their stratified samples."""

    scene: SceneFrames
    context: np.ndarray
    unseen: np.ndarray
    grid: MapGrid
    rays: dict[str, torch.Tensor]
    generator: torch.Generator
    context_rgb: np.ndarray | None = None
    """The encoder's view of the context frames [B, H, W, 3] uint8 under photometric augmentation (None: the
    scene's own frames)."""

    def context_tensors(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The context frames as :func:`~rnr.model.frames_to_tensors` gives them, with ``context_rgb``'s colour
        where the clip is augmented."""
        rgb, depth, poses = frames_to_tensors(self.scene, self.context)
        if self.context_rgb is not None:
            rgb = torch.from_numpy(self.context_rgb).permute(0, 3, 1, 2).float() / 255.0
        return rgb, depth, poses


def draw_clip(scenes: Sequence[SceneFrames], cfg: TrainAutoencoderConfig, model_cfg: ModelConfig, seed: int,
              step: int, clip: int = 0) -> ClipDraw:
    """Clip ``clip`` of ``step``: deterministic given ``(seed, step, clip)``, whichever process draws it."""
    rng, gen = step_rng(seed, step, stream=clip)
    scene = scenes[int(rng.integers(0, len(scenes)))]
    context, unseen = sample_clip(len(scene), cfg, rng)
    grid = clip_grid(scene.poses[np.concatenate([context, unseen])], model_cfg, rng)
    half = cfg.rays // 2
    batches = [sample_rays(scene, context, half, rng), sample_rays(scene, unseen, cfg.rays - half, rng)]
    rays = {k: torch.cat([b[k] for b in batches]) for k in batches[0]}
    context_rgb = None
    if cfg.photometric.enabled:  # drawn after everything else: the default clips stay what they always were
        response = draw_response(cfg.photometric, rng)
        rays["rgb"] = torch.from_numpy(apply_colour(rays["rgb"].numpy(), response))
        context_rgb = camera_input(scene.rgb[context], response, rng)
    return ClipDraw(scene, context, unseen, grid, rays, gen, context_rgb)


def _piece_generator(draw: ClipDraw, first: int, samples: int, device: torch.device) -> torch.Generator:
    """The generator whose next draw gives the stratified samples of rays ``first:`` of the clip.

    On the CPU the clip generator is advanced past the ``first`` rays' draws, so a piece gets
    exactly the samples the whole clip would give it; CUDA generators cannot be advanced so, and
    a piece gets its own seeded stream (deterministic for a given number of processes)."""
    gen = draw.generator
    if device.type == "cpu":
        if first:
            torch.rand(first, samples, generator=gen)
        return gen
    cuda_gen = torch.Generator(device=device)
    cuda_gen.manual_seed(int(np.random.SeedSequence([gen.initial_seed(), first]).generate_state(1)[0]))
    return cuda_gen


class ClipPieces(nn.Module):
    """One process's forward pass of a step: for each piece (a clip and a range of its rays), build
    the clip's map from its context frames and render that range of rays.  It wraps the model so
    that DistributedDataParallel sees one forward per step.  After a forward, :attr:`diagnostics`
    holds the weight head's :func:`~rnr.mapping.logit_spread` over this process's context frames
    (none without ``weight``), ``height_r2`` and ``height_r2_cell``, the mean
    :func:`~rnr.mapping.height_r2` of its clips over all their pixels and within cells, and ``colour_r2``
    and ``colour_r2_cell``, the mean :func:`~rnr.mapping.colour_probe.colour_r2` (how much of the context
    frames' colour a linear fit on their latents recovers, per pixel and per cell), when ``diagnostics``
    (``train_autoencoder.diagnostics``) is on.
    With ``logit_l2`` > 0 each prediction also holds ``logit_penalty`` (a scalar): ``logit_l2`` x the
    mean squared weight logit over the clip's registered pixels, times the piece's share of the clip's
    rays, so the pieces of a clip add up to one penalty; with ``height_decorrelation`` > 0 likewise
    ``height_penalty``, that weight x the clip's ``height_r2_cell``; with ``colour_retention`` > 0
    ``colour_penalty``, that weight x (1 - the ridge :func:`~rnr.mapping.colour_probe.colour_share` of the
    context pixels, or of the clip map's cells with ``colour_retention_cells``: each cell's mean latent against its
    pixels' mean colour), which keeps their colour linearly readable from their latents; with
    ``surface_colour_weight`` > 0 ``surface_penalty``, that weight x the piece's part of the clip's mean L1
    between the field's colour at its rays' sensor surface points and their pixels' colour; with
    ``free_space_weight`` > 0 ``free_space_penalty``, that weight x the piece's part of the clip's mean
    :func:`free_space_opacity` (margin ``free_space_margin``)."""

    def __init__(self, model: RNRMapModel, logit_l2: float = 0.0, height_decorrelation: float = 0.0,
                 colour_retention: float = 0.0, diagnostics: bool = True, surface_colour_weight: float = 0.0,
                 colour_retention_cells: bool = False, free_space_weight: float = 0.0,
                 free_space_margin: float = 0.1):
        super().__init__()
        self.model, self.logit_l2, self.height_decorrelation = model, logit_l2, height_decorrelation
        self.colour_retention, self.measure = colour_retention, diagnostics
        self.colour_retention_cells = colour_retention_cells
        self.surface_colour_weight = surface_colour_weight
        self.free_space_weight, self.free_space_margin = free_space_weight, free_space_margin
        self.diagnostics: dict[str, float] = {}

    def forward(self, draws: dict[int, ClipDraw], pieces: list[tuple[int, int, int]],
                device: torch.device) -> list[dict[str, torch.Tensor]]:
        model, preds, spreads, r2s = self.model, [], [], []
        for c, first, stop in pieces:
            draw = draws[c]
            rgb, depth, poses = (t.to(device) for t in draw.context_tensors())
            K = torch.from_numpy(draw.scene.K.astype(np.float32)).to(device)
            M, _, local = model.build_map(rgb, depth, K, poses, draw.grid)
            if local.logits is not None:
                spreads.append(logit_spread(local.logits, local.mask, model.encoder.logit_bound))
            rays = {k: v[first:stop].to(device) for k, v in draw.rays.items()}
            gen = _piece_generator(draw, first, model.renderer.cfg.samples, device)
            pred = model.renderer.render_rays(M, draw.grid.origin_xy, draw.grid.cell_size, rays["origins"],
                                              rays["dirs"], rays["z_scale"], stratified=True, generator=gen,
                                              chunk=stop - first, with_weights=self.free_space_weight > 0)
            share = (stop - first) / len(draw.rays["rgb"])
            n_valid = int((draw.rays["depth"] > 0).sum())  # the clip's rays with depth
            if self.free_space_weight > 0:
                weights, t = pred.pop("weights"), pred.pop("t")
                pred["free_space_penalty"] = self.free_space_weight * free_space_opacity(
                    weights, t, rays, self.free_space_margin, n_valid)
            if self.surface_colour_weight > 0:
                pred["surface_penalty"] = self.surface_colour_weight * surface_colour_l1(
                    model.renderer, M, draw.grid, rays, n_valid)
            if self.logit_l2 > 0 and local.logits is not None:
                pred["logit_penalty"] = self.logit_l2 * share * logit_l2_penalty(local.logits, local.mask)
            bands = model.encoder.pe_bands
            if self.measure or self.height_decorrelation > 0:
                with torch.set_grad_enabled(torch.is_grad_enabled() and self.height_decorrelation > 0):
                    r2_cell = height_r2(local.latents, local.heights, local.mask, bands, local.cells)
            if self.height_decorrelation > 0:
                pred["height_penalty"] = (self.height_decorrelation * share * r2_cell).float()
            if self.colour_retention > 0:
                cells = local.cells if self.colour_retention_cells else None
                kept = colour_share(local.latents, rgb, local.mask, cells, ridge=COLOUR_RIDGE)
                pred["colour_penalty"] = (self.colour_retention * share * (1 - kept)).float()
            if self.measure:
                with torch.no_grad():
                    r2 = float(height_r2(local.latents, local.heights, local.mask, bands))
                    colour = (colour_r2(local.latents, rgb, local.mask),
                              colour_r2(local.latents, rgb, local.mask, local.cells))
                r2s.append((r2, float(r2_cell.detach()), *colour))
            preds.append(pred)
        self.diagnostics = mean_spread(spreads)
        if r2s:
            names = ("height_r2", "height_r2_cell", "colour_r2", "colour_r2_cell")
            self.diagnostics.update({k: float(np.mean([r[i] for r in r2s])) for i, k in enumerate(names)})
        return preds


COLOUR_RIDGE = 1e-3
"""Ridge of the colour-retention fit, relative to the latents' mean variance (bounds its gradient)."""

PENALTIES = ("logit_penalty", "height_penalty", "colour_penalty", "surface_penalty", "free_space_penalty")
"""The keys of :class:`ClipPieces`' predictions that training_step adds to the loss, in this order."""


def surface_colour_l1(renderer: MapRenderer, map_latents: torch.Tensor, grid: MapGrid, rays: dict[str, torch.Tensor],
                      n_valid: int) -> torch.Tensor:
    """Sum over ``rays`` with sensor depth of the L1 error (mean over RGB) of the field's colour at their surface
    points, divided by ``n_valid`` (the clip's rays with depth, so a clip's pieces add up to its mean).

    ``map_latents`` [D, U, V] on ``grid``; ``rays``: origins, dirs [R, 3], z_scale, depth [R] (metres), rgb [R, 3].
    Departure from the paper (which trains on rendered pixels only): volume rendering spreads a ray's colour
    error over every sample in proportion to its weight, so while the geometry is blurred the field's colour
    at the surface is barely trained; on oracle latents this term lifts it from 19.86 to 21.75 dB on Table I's
    Full frames, though the render itself does not follow (docs/studies/recon-diagnostics.md, section 5)."""
    valid = rays["depth"] > 0
    if not n_valid or not bool(valid.any()):
        return map_latents.sum() * 0
    points = surface_points(rays["origins"][valid], rays["dirs"][valid], rays["z_scale"][valid], rays["depth"][valid])
    colour = renderer.colour_at(map_latents, grid.origin_xy, grid.cell_size, points)
    return (colour - rays["rgb"][valid]).abs().mean(dim=-1).sum() / n_valid


def free_space_opacity(weights: torch.Tensor, t: torch.Tensor, rays: dict[str, torch.Tensor], margin: float,
                       n_valid: int) -> torch.Tensor:
    """Sum over ``rays`` with sensor depth of the compositing weight of their samples more than ``margin`` metres in
    front of the sensor's surface (the opacity a ray gathers in space the sensor saw empty), divided by ``n_valid``
    (the clip's rays with depth, so a clip's pieces add up to its mean).

    ``weights``, ``t`` [R, n] (:meth:`MapRenderer.render_rays` ``with_weights``); ``rays``: depth [R] (camera z,
    metres, 0 = none) and z_scale [R]; the surface's distance along a ray is ``depth / z_scale``.
    Departure from the paper (photometric and depth losses on the composite only): the depth L1 on ``sum w t``
    moves every sample's density by one shared error, so a density blurred over about a cell in front of the
    wall is never singled out, volume rendering stops short and the pixel's colour is read at points in free
    space whose cells hold other colours (docs/studies/recon-diagnostics.md, section 13). The term asks those
    samples alone to be empty, as depth-supervised NeRFs' line-of-sight "empty" losses do."""
    valid = rays["depth"] > 0
    if not n_valid or not bool(valid.any()):
        return weights.sum() * 0
    surface = rays["depth"] / rays["z_scale"]  # [R] distance along the ray
    ahead = (t < (surface - margin)[:, None]) & valid[:, None]
    return (weights * ahead).sum() / n_valid


def logit_l2_penalty(logits: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean squared weight logit over the registered pixels: ``logits`` [B, H, W] (bounded), ``mask``
    [B, H, W] bool -> scalar (0 when nothing is registered).

    Softmax ignores the logits' common mode and Adam turns the rendering loss's small, noisy gradients
    into lr-sized steps, so without a restoring force the head random-walks into the tanh bound; this
    L2 term holds the logits near 0 (beta near uniform) unless the rendering loss keeps asking otherwise."""
    values = logits[mask]
    return (values ** 2).mean() if values.numel() else logits.sum() * 0


def piece_loss(pred: dict[str, torch.Tensor], rays: dict[str, torch.Tensor], first: int, stop: int,
               depth_weight: float) -> tuple[torch.Tensor, torch.Tensor, dict[str, float] | None]:
    """A piece's share of its clip's :func:`reconstruction_loss` and of its statistics.

    ``rays``: the clip's whole ray set (CPU), of which ``pred`` renders ``first:stop``.  Returns
    (loss part, float64 [3] = parts of l1_rgb, l1_depth and the colour MSE, the statistics of
    :func:`reconstruction_loss` when the piece is the whole clip, else None); the parts of the pieces
    of a clip sum to the clip's values (up to float summation order)."""
    n, device = len(rays["rgb"]), pred["rgb"].device
    if first == 0 and stop == n:  # a whole clip: reconstruction_loss itself
        rays = {k: v.to(device) for k, v in rays.items()}
        loss, stats = reconstruction_loss(pred, rays, depth_weight)
        mse = float(((pred["rgb"].detach() - rays["rgb"]) ** 2).mean())
        return loss, torch.tensor([stats["l1_rgb"], stats["l1_depth"], mse], dtype=torch.float64), stats
    rgb, depth = rays["rgb"][first:stop].to(device), rays["depth"][first:stop].to(device)
    err = pred["rgb"] - rgb
    l1_rgb = err.abs().sum() / (3 * n)
    valid = depth > 0
    n_valid = int((rays["depth"] > 0).sum())
    l1_depth = ((pred["depth"][valid] - depth[valid]).abs().sum() / n_valid if n_valid
                else pred["depth"].sum() * 0)
    sq = float((err.detach() ** 2).sum()) / (3 * n)
    parts = torch.tensor([float(l1_rgb.detach()), float(l1_depth.detach()), sq], dtype=torch.float64)
    return l1_rgb + depth_weight * l1_depth, parts, None


def training_step(model: RNRMapModel, scenes: Sequence[SceneFrames], cfg: TrainAutoencoderConfig, seed: int,
                  step: int, ctx: DistContext | None = None,
                  forward: nn.Module | None = None) -> tuple[torch.Tensor, dict[str, float]]:
    """This process's loss of ``step`` and the step's statistics over all processes.

    The step is ``cfg.clips_per_step`` clips of ``cfg.rays`` rays, deterministic given ``(seed,
    step)``; the process takes its share (:func:`rnr.training.distributed.shard_clips`).  The loss
    returned is this process's part of the step's mean clip loss times the number of processes, so
    DDP's gradient average is the gradient of the whole step's loss.  ``forward`` is the
    (DDP-wrapped) :class:`ClipPieces` of ``model``; the statistics are all-reduced.
    """
    ctx = ctx or DistContext()
    forward = forward or ClipPieces(model, cfg.logit_l2, cfg.height_decorrelation, cfg.colour_retention,
                                    cfg.diagnostics, cfg.surface_colour_weight, cfg.colour_retention_level == "cell",
                                    cfg.free_space_weight, cfg.free_space_margin_m)
    clips = cfg.clips_per_step
    pieces = shard_clips(clips, cfg.rays, ctx.rank, ctx.world_size)
    draws = {c: draw_clip(scenes, cfg, model.cfg, seed, step, c) for c, _, _ in pieces}
    preds = forward(draws, pieces, ctx.device)
    parts = [piece_loss(pred, draws[c].rays, first, stop, cfg.depth_weight)
             for pred, (c, first, stop) in zip(preds, pieces, strict=True)]
    penalties = [pred[k] for pred in preds for k in PENALTIES if k in pred]
    if clips == 1 and not ctx.is_distributed:  # the plain single-clip step, exactly as it always was
        return sum(penalties, parts[0][0]), parts[0][2]
    loss = torch.stack([p[0] for p in parts]).sum() / clips
    if penalties:
        loss = loss + torch.stack(penalties).sum() / clips
    if ctx.is_distributed:
        loss = loss * ctx.world_size
    l1_rgb, l1_depth, mse = (float(v) for v in all_reduce_sum(sum(p[1] for p in parts) / clips, ctx))
    return loss, {"loss": l1_rgb + cfg.depth_weight * l1_depth, "l1_rgb": l1_rgb, "l1_depth": l1_depth,
                  "psnr": -10.0 * math.log10(max(mse, 1e-10))}


CHECKPOINT_SECTIONS = {"model": ModelConfig, "train": TrainAutoencoderConfig, "data": DataConfig,
                       "synthetic": SyntheticConfig}
"""The config classes of :func:`checkpoint_config`'s sections (saved ones are read with their defaults)."""


def checkpoint_config(cfg: Config, variant: Variant) -> dict[str, Any]:
    """What a checkpoint must agree with to be resumed."""
    return {"data_seed": cfg.data_seed, "train_seed": cfg.train_seed, "variant": variant.tag,
            "model": to_dict(cfg.model), "train": to_dict(cfg.train_autoencoder),
            "data": to_dict(cfg.data), "synthetic": to_dict(cfg.synthetic)}


def parameter_groups(model: RNRMapModel, cfg: TrainAutoencoderConfig) -> list[dict[str, Any]]:
    """Adam's parameter groups: the weight-logit head at ``cfg.logit_lr_scale`` x lr, the rest at lr.

    Adam moves each parameter by about lr a step whatever its gradient's size, and the head's
    common mode and contrast are free under softmax, so at the full lr they run into the tanh bound."""
    head = model.encoder.logit_head
    head_ids = {id(p) for p in head.parameters()} if head is not None else set()
    groups = [{"params": [p for p in model.parameters() if id(p) not in head_ids]}]
    if head is not None:
        groups.append({"params": list(head.parameters()), "lr": cfg.lr * cfg.logit_lr_scale})
    return groups


def train_autoencoder(cfg: Config, variant: Variant, scenes: Sequence[SceneFrames], model_path: Path,
                      checkpoint_path: Path, stop_after: int | None = None,
                      ctx: DistContext | None = None) -> dict[str, Any]:
    """Train one variant, resuming from ``checkpoint_path`` when it holds a compatible checkpoint.

    Writes the final weights to ``model_path`` and returns a summary with the loss history.
    ``stop_after`` ends the run early after that many steps (tests use it to simulate a kill).
    ``ctx`` (:func:`rnr.training.distributed.distributed`): this process's rank and device; the
    default is one process on the CPU.  With several processes the model is wrapped in
    DistributedDataParallel, every process returns the same summary, and only rank 0 writes files.

    The run holds the checkpoint's lock file (:func:`rnr.training.checkpoint.checkpoint_lock`, on rank 0):
    a second run on the same checkpoint refuses to start.  A damaged checkpoint is refused, not resumed
    (:func:`rnr.training.checkpoint.resumable_checkpoint`); one of another configuration starts afresh.
    """
    with checkpoint_lock(checkpoint_path, enabled=ctx is None or ctx.is_main):
        return _train_autoencoder(cfg, variant, scenes, model_path, checkpoint_path, stop_after, ctx)


def _train_autoencoder(cfg: Config, variant: Variant, scenes: Sequence[SceneFrames], model_path: Path,
                       checkpoint_path: Path, stop_after: int | None, ctx: DistContext | None) -> dict[str, Any]:
    """:func:`train_autoencoder`'s run, under its checkpoint lock."""
    from torch.nn.parallel import DistributedDataParallel

    ctx = ctx or DistContext()
    tcfg = cfg.train_autoencoder
    torch.manual_seed(cfg.train_seed)  # initial weights
    model = RNRMapModel(cfg.model, variant).to(ctx.device)
    optimizer = torch.optim.Adam(parameter_groups(model, tcfg), lr=tcfg.lr)
    modules = {"model": model}
    ck_cfg = checkpoint_config(cfg, variant)
    history: list[dict[str, float]] = []
    start = 0
    say = print if ctx.is_main else (lambda *_: None)
    blob = resumable_checkpoint(checkpoint_path, ck_cfg, CHECKPOINT_SECTIONS, f"train_autoencoder[{variant.tag}]",
                                say)
    if blob is not None:
        restore(blob, modules, optimizer)
        start, history = blob["step"], blob["history"]
        say(f"train_autoencoder[{variant.tag}]: resuming from step {start} ({checkpoint_path})")
    # no logits without weight: no logit penalty
    pieces = ClipPieces(model, tcfg.logit_l2, tcfg.height_decorrelation, tcfg.colour_retention, tcfg.diagnostics,
                        tcfg.surface_colour_weight, tcfg.colour_retention_level == "cell", tcfg.free_space_weight,
                        tcfg.free_space_margin_m)
    forward: nn.Module = pieces
    if ctx.is_distributed:
        forward = DistributedDataParallel(pieces, device_ids=None)
    base_lrs = [g.get("lr", tcfg.lr) for g in parameter_groups(model, tcfg)]
    t0 = time.perf_counter()
    end = tcfg.steps if stop_after is None else min(tcfg.steps, start + stop_after)
    bar = tqdm(range(start, end), desc=f"train {variant.tag}", unit="step", initial=start, total=tcfg.steps,
               disable=not ctx.is_main)
    for step in bar:
        loss, stats = training_step(model, scenes, tcfg, cfg.train_seed, step, ctx, forward)
        # a function of the step only, so a resumed run continues the same schedule; the default (no warm-up,
        # ratio 1) gives exactly 1.0, the constant rate
        scale = warmup_cosine(step, tcfg.steps, tcfg.warmup_steps, tcfg.lr_final_ratio)
        for group, base in zip(optimizer.param_groups, base_lrs, strict=True):
            group["lr"] = base * scale
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if not math.isfinite(stats["loss"]):  # the step's loss over all processes: every rank stops
            raise FloatingPointError(f"train_autoencoder[{variant.tag}]: loss is {stats['loss']} at step {step}")
        if tcfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(model.parameters(), tcfg.grad_clip)
        optimizer.step()
        history.append({"step": step, **stats, **pieces.diagnostics})  # diagnostics: this process's clips
        if step % 10 == 0:
            bar.set_postfix(loss=f"{stats['loss']:.4f}", psnr=f"{stats['psnr']:.2f}")
        if ctx.is_main and ((step + 1) % tcfg.checkpoint_every == 0 or step + 1 == end):
            save_checkpoint(checkpoint_path, step + 1, modules, optimizer, history, ck_cfg)
    seconds = time.perf_counter() - t0
    if end == tcfg.steps and ctx.is_main:
        save_model(model_path, model, variant, cfg.model)
    barrier(ctx)  # the files exist before any process returns
    done = end - start
    tail = history[-max(1, len(history) // 10):]
    return {
        "variant": variant.tag, "steps": len(history), "seconds": round(seconds, 1),
        "seconds_per_step": round(seconds / max(done, 1), 4),
        "final_loss": round(float(np.mean([h["loss"] for h in tail])), 5),
        "final_psnr": round(float(np.mean([h["psnr"] for h in tail])), 3),
        **({k: round(float(np.nanmean([h[k] for h in tail])), 4) for k in ("logit_std", "logit_saturated")}
           if variant.weight and tail and "logit_std" in tail[0] else {}),
        **{k: round(float(np.mean([h[k] for h in tail])), 4)
           for k in ("height_r2", "height_r2_cell", "colour_r2", "colour_r2_cell") if tail and k in tail[0]},
        "processes": ctx.world_size,
        "threads": torch.get_num_threads(),  # CPU reductions (conv / matmul backward) differ in the last bits per count
        "history": history,
    }
