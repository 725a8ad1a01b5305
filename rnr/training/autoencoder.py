"""Training RNR-Map++ as an autoencoder: encoder -> registered map -> renderer -> the images again.

Each step draws a clip of ``clip_frames`` frames ``clip_stride`` apart from one training scene.
Every ``context_every``-th frame is a *context* frame: the encoder registers it into a map (F_reg,
eqs. 4 and 7, with gradients).  The renderer, conditioned on that map, renders random rays of
the context frames (*seen*) and of the other clip frames (*unseen*), half each, and the loss is
L1 colour + ``depth_weight`` x L1 z-depth (depth only where the sensor measured it).  Adam.

Randomness comes from ``(seed, step)`` only (:func:`rnr.training.checkpoint.step_rng`), so a
run killed and resumed from its last checkpoint ends exactly where an uninterrupted run ends.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from rnr.config import Config, ModelConfig, TrainAutoencoderConfig, to_dict
from rnr.data.store import SceneFrames, load_scene
from rnr.errors import DataError
from rnr.io.atomic import atomic_write_bytes
from rnr.mapping import MapEncoder, MapGrid, grid_for_scene, register_frames, weighted_map
from rnr.rendering import MapRenderer, camera_rays
from rnr.training.checkpoint import load_checkpoint, restore, save_checkpoint, step_rng


@dataclass(frozen=True)
class Variant:
    """One cell of the Weight x PE grid."""

    weight: bool
    pe: bool

    @property
    def tag(self) -> str:
        """``true_true`` etc., as in the metrics keys ``recon.<weight>_<pe>``."""
        return f"{str(self.weight).lower()}_{str(self.pe).lower()}"

    @property
    def label(self) -> str:
        if self.weight and self.pe:
            return "RNR-Map++"
        if not self.weight and not self.pe:
            return "RNR-Map"
        return "Weight only" if self.weight else "PE only"


class RNRMapModel(nn.Module):
    """Encoder and map-conditioned renderer of one variant."""

    def __init__(self, cfg: ModelConfig, variant: Variant):
        super().__init__()
        self.cfg = cfg
        self.variant = variant
        self.encoder = MapEncoder(cfg.encoder, weight=variant.weight, pe=variant.pe)
        self.renderer = MapRenderer(cfg.renderer, cfg.encoder.latent_dim)

    def build_map(self, rgb: torch.Tensor, depth: torch.Tensor, K: torch.Tensor, T_wc: torch.Tensor,
                  grid: MapGrid) -> tuple[torch.Tensor, torch.Tensor]:
        """Map of a batch of frames: rgb [B, 3, H, W] in [0, 1], depth [B, H, W] m, T_wc [B, 4, 4]
        -> (M [D, U, V], N [U, V])."""
        local = register_frames(self.encoder, rgb, depth, K, T_wc, grid, self.cfg.map)
        S, N = local.S.sum(0), local.N.sum(0)
        return weighted_map(S, N), N


def frames_to_tensors(scene: SceneFrames, idx: np.ndarray) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """rgb [B, 3, H, W] in [0, 1], depth [B, H, W] metres, poses [B, 4, 4] (float32) of frames ``idx``."""
    rgb = torch.from_numpy(scene.rgb[idx]).permute(0, 3, 1, 2).float() / 255.0
    depth = torch.from_numpy(scene.depth[idx].astype(np.float32) / 1000.0)
    poses = torch.from_numpy(scene.poses[idx].astype(np.float32))
    return rgb, depth, poses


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


def training_step(model: RNRMapModel, scenes: list[SceneFrames], cfg: TrainAutoencoderConfig, seed: int,
                  step: int) -> tuple[torch.Tensor, dict[str, float]]:
    """Loss of one clip (seen and unseen rays) at ``step``; deterministic given ``(seed, step)``."""
    rng, gen = step_rng(seed, step)
    scene = scenes[int(rng.integers(0, len(scenes)))]
    context, unseen = sample_clip(len(scene), cfg, rng)
    rgb, depth, poses = frames_to_tensors(scene, context)
    grid = clip_grid(scene.poses[np.concatenate([context, unseen])], model.cfg, rng)
    K = torch.from_numpy(scene.K.astype(np.float32))
    M, _ = model.build_map(rgb, depth, K, poses, grid)
    half = cfg.rays // 2
    batches = [sample_rays(scene, context, half, rng), sample_rays(scene, unseen, cfg.rays - half, rng)]
    rays = {k: torch.cat([b[k] for b in batches]) for k in batches[0]}
    pred = model.renderer.render_rays(M, grid.origin_xy, grid.cell_size, rays["origins"], rays["dirs"],
                                      rays["z_scale"], stratified=True, generator=gen, chunk=cfg.rays)
    return reconstruction_loss(pred, rays, cfg.depth_weight)


def load_split(resized_dir: Path, split: str) -> list[SceneFrames]:
    """Every resized scene of ``split`` (in ``index.json`` order)."""
    import json

    index_path = resized_dir / "index.json"
    try:
        index = json.loads(index_path.read_text())
    except FileNotFoundError:
        raise DataError(f"{index_path}: missing (run the resize stage)") from None
    scenes = [load_scene(resized_dir / split / s["file"]) for s in index["splits"][split]["scenes"]]
    if not scenes:
        raise DataError(f"{index_path}: split {split} has no scenes")
    return scenes


def checkpoint_config(cfg: Config, variant: Variant) -> dict[str, Any]:
    """What a checkpoint must agree with to be resumed."""
    return {"seed": cfg.seed, "variant": variant.tag, "model": to_dict(cfg.model),
            "train": to_dict(cfg.train_autoencoder), "data": to_dict(cfg.data), "synthetic": to_dict(cfg.synthetic)}


def train_autoencoder(cfg: Config, variant: Variant, scenes: list[SceneFrames], model_path: Path,
                      checkpoint_path: Path, stop_after: int | None = None) -> dict[str, Any]:
    """Train one variant, resuming from ``checkpoint_path`` when it holds a compatible checkpoint.

    Writes the final weights to ``model_path`` and returns a summary with the loss history.
    ``stop_after`` ends the run early after that many steps (tests use it to simulate a kill).
    """
    tcfg = cfg.train_autoencoder
    torch.manual_seed(cfg.seed)  # initial weights
    model = RNRMapModel(cfg.model, variant)
    optimizer = torch.optim.Adam(model.parameters(), lr=tcfg.lr)
    modules = {"model": model}
    ck_cfg = checkpoint_config(cfg, variant)
    history: list[dict[str, float]] = []
    start = 0
    if checkpoint_path.exists():
        try:
            blob = load_checkpoint(checkpoint_path, ck_cfg)
        except DataError as err:
            print(f"train_autoencoder[{variant.tag}]: starting afresh: {err}")
        else:
            restore(blob, modules, optimizer)
            start, history = blob["step"], blob["history"]
            print(f"train_autoencoder[{variant.tag}]: resuming from step {start} ({checkpoint_path})")
    t0 = time.perf_counter()
    end = tcfg.steps if stop_after is None else min(tcfg.steps, start + stop_after)
    bar = tqdm(range(start, end), desc=f"train {variant.tag}", unit="step", initial=start, total=tcfg.steps)
    for step in bar:
        loss, stats = training_step(model, scenes, tcfg, cfg.seed, step)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if not torch.isfinite(loss):
            raise FloatingPointError(f"train_autoencoder[{variant.tag}]: loss is {float(loss)} at step {step}")
        if tcfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(model.parameters(), tcfg.grad_clip)
        optimizer.step()
        history.append({"step": step, **stats})
        if step % 10 == 0:
            bar.set_postfix(loss=f"{stats['loss']:.4f}", psnr=f"{stats['psnr']:.2f}")
        if (step + 1) % tcfg.checkpoint_every == 0 or step + 1 == end:
            save_checkpoint(checkpoint_path, step + 1, modules, optimizer, history, ck_cfg)
    seconds = time.perf_counter() - t0
    if end == tcfg.steps:
        save_model(model_path, model, variant, cfg.model)
    done = end - start
    tail = history[-max(1, len(history) // 10):]
    return {
        "variant": variant.tag, "steps": len(history), "seconds": round(seconds, 1),
        "seconds_per_step": round(seconds / max(done, 1), 4),
        "final_loss": round(float(np.mean([h["loss"] for h in tail])), 5),
        "final_psnr": round(float(np.mean([h["psnr"] for h in tail])), 3),
        "history": history,
    }


def save_model(path: Path, model: RNRMapModel, variant: Variant, cfg: ModelConfig) -> None:
    """Final weights plus the configuration they need (loads with ``weights_only=True``)."""
    import io

    buf = io.BytesIO()
    torch.save({"state": model.state_dict(), "variant": variant.tag, "model": to_dict(cfg)}, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_model(path: Path, cfg: ModelConfig, variant: Variant) -> RNRMapModel:
    """A trained model; refuses weights made for another variant or model configuration."""
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise DataError(f"{path}: no such model (run train_autoencoder)") from None
    except Exception as err:
        raise DataError(f"{path}: not a readable model ({err})") from None
    if blob.get("variant") != variant.tag:
        raise DataError(f"{path}: weights of variant {blob.get('variant')}, expected {variant.tag}")
    if blob.get("model") != to_dict(cfg):
        theirs = blob.get("model") or {}
        keys = sorted(k for k in set(theirs) | set(to_dict(cfg)) if theirs.get(k) != to_dict(cfg).get(k))
        raise DataError(f"{path}: made with a different model configuration (model.{', model.'.join(keys)})")
    model = RNRMapModel(cfg, variant)
    model.load_state_dict(blob["state"])
    model.eval()
    return model
