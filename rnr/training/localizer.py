"""Training the correlation localizer (Section IV-B) on frozen RNR-Map(++) encoders.

Methods: ``rnr_map`` = the unweighted, PE-less autoencoder variant with the plain rotation (the
original RNR-Map); ``proposed`` = the variant of the top-level ``weight`` / ``pe`` with the weighted
rotation of eq. 8.

Data, computed once before the loop with the frozen encoder:
* one key map per training scene from its ``map_frames`` on ``grid_for_scene``.  Each step shifts it by
  a random whole number of cells (up to ``origin_shift_cells``) with zero fill: exactly the map that
  registering into a grid with that shifted origin gives (whole-cell shifts keep every in-cell position,
  so the positional encoding is unchanged), without re-encoding the frames;
* ``key_rotations`` - 1 more key maps per scene (:func:`rotated_scene`): the map frames registered again in
  the world turned about the vertical by k * 360 / ``key_rotations`` degrees, on the grid centred there.  The
  net sees the scene's layout in other headings (the synthetic rooms are axis-aligned, so 90 degree turns keep
  them so); a step draws among all of them, the held-out accuracy uses the scene as recorded;
* the query maps of ``query_pool`` random frames per scene (egocentric, ``rnr.localization.query``);
* ``eval_queries`` further held-out frames per scene (neither map nor pool frames) for the accuracy.

A step draws one scene, a shift and ``batch`` pool queries; the target is a Gaussian (std
``target_sigma_cells``) over the cells around the camera position, linear between the two yaw bins
nearest to its yaw, restricted to the key's search area and renormalised; the loss is the
cross-entropy with the log heatmap; Adam with a linear warm-up and a cosine decay of the learning rate
(:func:`rnr.training.schedule.warmup_cosine`) and a clipped gradient norm.  Every ``validate_every`` steps
the held-out queries' top-1 accuracy goes into the history (the validation curve of the loss figure).
Randomness comes from ``(seed, step)`` only, so a run resumed from a checkpoint equals an uninterrupted
one.

Under ``torchrun --nproc_per_node=N`` (:mod:`rnr.training.distributed`) every process draws the whole step
and takes a contiguous share of its ``batch`` queries (:func:`~rnr.training.distributed.shard_range`); the
net is wrapped in DistributedDataParallel, and each share's loss is its cross-entropy *sum* over the
step's queries used on all processes, so the averaged gradient is the whole step's.  The result does not
depend on the number of processes (up to float summation order).  Only rank 0 writes files.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor
from torch.nn.parallel import DistributedDataParallel
from tqdm import tqdm

from rnr.config import (
    Config,
    DataConfig,
    LocalizerConfig,
    MapConfig,
    ModelConfig,
    SyntheticConfig,
    TrainLocalizerConfig,
    to_dict,
)
from rnr.data.store import SceneFrames
from rnr.device import resolve_device
from rnr.errors import DataError
from rnr.localization.heatmap import Heatmap
from rnr.localization.net import KeyMap, LocalizationNet, save_localizer
from rnr.localization.pose import camera_tilt, planar_pose
from rnr.localization.query import query_map
from rnr.mapping import GlobalMap, MapEncoder, grid_for_scene, register_frames
from rnr.model import Variant, frames_to_tensors, load_model
from rnr.training.checkpoint import checkpoint_lock, restore, resumable_checkpoint, save_checkpoint, step_rng
from rnr.training.distributed import DistContext, all_reduce_sum, barrier, shard_range
from rnr.training.schedule import warmup_cosine

METHODS = ("rnr_map", "proposed")


def method_variant(cfg: Config, method: str) -> tuple[Variant, str]:
    """(autoencoder variant, rotation) of a method name."""
    if method == "rnr_map":
        return Variant(weight=False, pe=False), "plain"
    if method == "proposed":
        return Variant(weight=cfg.weight, pe=cfg.pe), cfg.localizer.proposed_rotation
    raise ValueError(f"unknown localizer method {method!r}; expected one of {METHODS}")


# ---------------------------------------------------------------------------------------------- data


@dataclass
class SceneData:
    """One training scene: base key map (M [D, U, V], N [U, V], grid) and query maps with true poses."""

    key_M: Tensor
    key_N: Tensor
    origin_xy: tuple[float, float]
    cell_size: float
    query_M: Tensor  # [Q, D, w, w]
    query_N: Tensor  # [Q, w, w]
    query_xya: np.ndarray  # [Q, 3] true (x, y, alpha)
    eval_M: Tensor  # [E, D, w, w]
    eval_N: Tensor
    eval_xya: np.ndarray


def usable_frames(scene: SceneFrames, max_depth_m: float) -> np.ndarray:
    """Indices of frames with a finite pose and some valid depth."""
    finite = np.isfinite(scene.poses).all(axis=(1, 2))
    d = scene.depth.reshape(len(scene), -1)
    has_depth = ((d > 0) & (d <= max_depth_m * 1000.0)).any(axis=1)
    return np.flatnonzero(finite & has_depth)


def _query_maps(encoder: MapEncoder, scene: SceneFrames, idx: np.ndarray, window: int, map_cfg: MapConfig,
                chunk: int = 16) -> tuple[Tensor, Tensor]:
    D, device = encoder.latent_dim, _device_of(encoder)
    if len(idx) == 0:
        return torch.zeros(0, D, window, window, device=device), torch.zeros(0, window, window, device=device)
    K = torch.from_numpy(scene.K.astype(np.float32)).to(device)
    Ms, Ns = [], []
    for start in range(0, len(idx), chunk):
        part = idx[start:start + chunk]
        rgb, depth, _ = (t.to(device) for t in frames_to_tensors(scene, part))
        q = query_map(encoder, rgb, depth, K, [camera_tilt(scene.poses[i]) for i in part], window, map_cfg)
        Ms.append(q.M)
        Ns.append(q.N)
    return torch.cat(Ms), torch.cat(Ns)


def _device_of(module: torch.nn.Module) -> torch.device:
    return next(module.parameters()).device


def _map_frames(scene: SceneFrames) -> np.ndarray:
    """The scene's map frames with a finite pose (the frames its key maps are built from)."""
    map_frames = np.asarray(scene.map_frames)
    return map_frames[np.isfinite(scene.poses[map_frames]).all(axis=(1, 2))]


def _key_map(encoder: MapEncoder, scene: SceneFrames, poses: np.ndarray, map_cfg: MapConfig,
             map_frames: np.ndarray) -> tuple[Tensor, Tensor, tuple[float, float], float]:
    """The key map of ``map_frames`` registered at ``poses`` [N, 4, 4] on the grid centred on them:
    (latents [D, U, V], N [U, V], origin, cell size), on the encoder's device."""
    device = _device_of(encoder)
    grid = grid_for_scene(poses, map_cfg)
    gmap = GlobalMap.empty(grid, map_cfg, encoder.latent_dim, weight=encoder.weight, pe=encoder.pe)
    K = torch.from_numpy(scene.K.astype(np.float32)).to(device)
    for start in range(0, len(map_frames), 16):
        part = map_frames[start:start + 16]
        rgb, depth, _ = (t.to(device) for t in frames_to_tensors(scene, part))
        T = torch.from_numpy(poses[part].astype(np.float32)).to(device)
        local = register_frames(encoder, rgb, depth, K, T, grid, map_cfg)
        gmap.add(local.S.cpu(), local.N.cpu())
    if not (gmap.N > 0).any():
        raise DataError(f"scene {scene.name}: its map frames register nothing (no key map to localize against)")
    return gmap.latents().to(device), gmap.N.clone().to(device), grid.origin_xy, grid.cell_size


def world_yaw(theta: float) -> np.ndarray:
    """[4, 4] rotation by ``theta`` (rad) about the world's vertical axis through its origin."""
    c, s = math.cos(theta), math.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def rotate_xya(xya: np.ndarray, theta: float) -> np.ndarray:
    """Planar poses [Q, 3] of :func:`world_yaw` (``theta``) applied to the world: positions turned about the
    origin, yaw plus ``theta`` wrapped to (-pi, pi]."""
    c, s = math.cos(theta), math.sin(theta)
    x, y, a = xya[:, 0], xya[:, 1], xya[:, 2] + theta
    return np.stack([c * x - s * y, s * x + c * y, np.arctan2(np.sin(a), np.cos(a))], axis=1)


@torch.no_grad()
def prepare_scene(encoder: MapEncoder, scene: SceneFrames, cfg: Config, rng: np.random.Generator) -> SceneData:
    """Key map, query pool and held-out queries of one scene (frozen encoder; tensors on its device)."""
    lc, tl, map_cfg = cfg.localizer, cfg.train_localizer, cfg.model.map
    map_frames = _map_frames(scene)
    key_M, key_N, origin_xy, cell_size = _key_map(encoder, scene, scene.poses, map_cfg, map_frames)
    candidates = np.setdiff1d(usable_frames(scene, map_cfg.max_depth_m), map_frames)
    candidates = rng.permutation(candidates)
    n_eval = min(tl.eval_queries, len(candidates) // 2)
    held_out, rest = candidates[:n_eval], candidates[n_eval:]
    pool = np.sort(rest if tl.query_pool == 0 else rest[:tl.query_pool])
    if len(pool) == 0:
        raise DataError(f"scene {scene.name}: no frame with a pose and depth left for training queries")
    qM, qN = _query_maps(encoder, scene, pool, lc.window, map_cfg)
    eM, eN = _query_maps(encoder, scene, np.sort(held_out), lc.window, map_cfg)
    return SceneData(key_M, key_N, origin_xy, cell_size, qM, qN,
                     planar_pose(scene.poses[pool]), eM, eN, planar_pose(scene.poses[np.sort(held_out)]))


@torch.no_grad()
def rotated_scene(encoder: MapEncoder, scene: SceneFrames, data: SceneData, theta: float,
                  map_cfg: MapConfig) -> SceneData:
    """``data`` in the scene's world turned by ``theta`` about the vertical (:func:`world_yaw`): the key map is
    the map frames registered again at the turned poses (an exact map of that world, positional encoding
    included, not a resampled image of the old one); the egocentric query maps are shared, their true poses
    turned (:func:`rotate_xya`)."""
    poses = world_yaw(theta)[None] @ scene.poses
    key_M, key_N, origin_xy, cell_size = _key_map(encoder, scene, poses, map_cfg, _map_frames(scene))
    return dataclasses.replace(data, key_M=key_M, key_N=key_N, origin_xy=origin_xy, cell_size=cell_size,
                               query_xya=rotate_xya(data.query_xya, theta), eval_xya=rotate_xya(data.eval_xya, theta))


def shift_map(M: Tensor, N: Tensor, du: int, dv: int) -> tuple[Tensor, Tensor]:
    """The map of a grid whose origin moved by (du, dv) cells: cell (u, v) takes old cell (u + du, v + dv),
    zeros where that falls outside.  ``M`` [D, U, V], ``N`` [U, V]."""
    U, V = N.shape
    M2, N2 = torch.zeros_like(M), torch.zeros_like(N)
    us, ud = (slice(du, U), slice(0, U - du)) if du >= 0 else (slice(0, U + du), slice(-du, U))
    vs, vd = (slice(dv, V), slice(0, V - dv)) if dv >= 0 else (slice(0, V + dv), slice(-dv, V))
    M2[:, ud, vd] = M[:, us, vs]
    N2[ud, vd] = N[us, vs]
    return M2, N2


# ---------------------------------------------------------------------------------------------- target, loss


def pose_target(xya: np.ndarray, origin_xy: tuple[float, float], cell_size: float, shape: tuple[int, int, int],
                sigma_cells: float) -> Tensor:
    """Target distributions [B, R, U, V] (unnormalised over masked cells) of true poses ``xya`` [B, 3]:
    a Gaussian of std ``sigma_cells`` around the position over cell centres (the containing cell if 0),
    times a linear split between the two yaw bins nearest to alpha."""
    R, U, V = shape
    B = len(xya)
    pos = (np.asarray(xya[:, :2], dtype=np.float64) - np.asarray(origin_xy)) / cell_size  # continuous cells
    if sigma_cells > 0:
        cu, cv = np.arange(U) + 0.5, np.arange(V) + 0.5
        gu = np.exp(-0.5 * ((cu[None] - pos[:, :1]) / sigma_cells) ** 2)
        gv = np.exp(-0.5 * ((cv[None] - pos[:, 1:]) / sigma_cells) ** 2)
        spatial = gu[:, :, None] * gv[:, None, :]
    else:
        spatial = np.zeros((B, U, V))
        iu, iv = np.floor(pos[:, 0]).astype(int), np.floor(pos[:, 1]).astype(int)
        inside = (iu >= 0) & (iu < U) & (iv >= 0) & (iv < V)
        spatial[np.flatnonzero(inside), iu[inside], iv[inside]] = 1.0
    rf = np.remainder(xya[:, 2], 2 * math.pi) / (2 * math.pi / R)
    r0 = np.floor(rf).astype(int) % R
    frac = rf - np.floor(rf)
    yaw = np.zeros((B, R))
    yaw[np.arange(B), r0] += 1 - frac
    yaw[np.arange(B), (r0 + 1) % R] += frac
    return torch.from_numpy(yaw[:, :, None, None] * spatial[:, None]).float()


def _usable(log_prob: Tensor, target: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """(finite cells [B, R, U, V], the target there, its mass [B], the queries with mass [B])."""
    finite = torch.isfinite(log_prob)
    t = torch.where(finite, target, torch.zeros_like(target))
    mass = t.flatten(1).sum(1)
    return finite, t, mass, mass > 1e-8


def heatmap_loss(log_prob: Tensor, target: Tensor) -> tuple[Tensor, int]:
    """Mean cross-entropy over the queries whose target has mass on finite cells (renormalised there).
    ``log_prob``, ``target`` [B, R, U, V] -> (loss, number of queries used)."""
    finite, t, mass, keep = _usable(log_prob, target)
    if not keep.any():
        return log_prob.new_zeros(()) * 0.0, 0
    t = t[keep] / mass[keep][:, None, None, None]
    lp = torch.where(finite[keep], log_prob[keep], torch.zeros_like(log_prob[keep]))
    return -(t * lp).flatten(1).sum(1).mean(), int(keep.sum())


def heatmap_loss_sum(log_prob: Tensor, target: Tensor) -> tuple[Tensor, int]:
    """(sum of the cross-entropies of the queries :func:`heatmap_loss` uses, their number); the sum stays on the
    autograd graph (as 0) when no query is used, so that a process with nothing to learn still joins DDP's
    gradient reduction."""
    finite, t, mass, keep = _usable(log_prob, target)
    lp = torch.where(finite, log_prob, torch.zeros_like(log_prob))
    t = torch.where(keep[:, None, None, None], t / mass.clamp_min(1e-8)[:, None, None, None], torch.zeros_like(t))
    return -(t * lp).flatten(1).sum(1).sum(), int(keep.sum())


def top1_within(log_prob: Tensor, xya: np.ndarray, origin_xy: tuple[float, float], cell_size: float,
                radius_m: float = 1.0) -> np.ndarray:
    """[B] bool: the heatmap's most probable cell lies within ``radius_m`` of the true position."""
    hits = []
    for lp, pose in zip(log_prob.detach(), xya, strict=True):
        best = Heatmap(lp.float().cpu(), origin_xy, cell_size).argmax()
        hits.append(float(np.hypot(best[0] - pose[0], best[1] - pose[1])) < radius_m)
    return np.array(hits, dtype=bool)


# ---------------------------------------------------------------------------------------------- training


class StepForward(torch.nn.Module):
    """One process's forward of a step: the key side of the (shifted) key map and the log heatmaps of its
    queries.  It wraps the net so that DistributedDataParallel sees one forward per step."""

    def __init__(self, net: LocalizationNet):
        super().__init__()
        self.net = net

    def forward(self, M: Tensor, N: Tensor, origin: tuple[float, float], cell_size: float, M_q: Tensor,
                N_q: Tensor) -> tuple[KeyMap, Tensor]:
        key = self.net.key_map(M, N, origin, cell_size)
        return key, self.net.log_heatmap_box(key, M_q, N_q)  # outside the box: -inf, no loss


def training_step(net: LocalizationNet, data: list[SceneData], tl: TrainLocalizerConfig, seed: int,
                  step: int, ctx: DistContext | None = None,
                  forward: torch.nn.Module | None = None) -> tuple[Tensor, dict[str, float]]:
    """This process's loss of one step (deterministic given ``(seed, step)``) and the step's statistics.

    One process: the mean cross-entropy of the ``batch`` queries.  Several (``ctx``): this process's share of
    the queries, its cross-entropy sum divided by the number of queries used on all processes, times the
    number of processes (DDP averages the gradients); ``forward`` is the DDP-wrapped :class:`StepForward`."""
    ctx = ctx or DistContext()
    forward = forward or StepForward(net)
    rng, _ = step_rng(seed, step, stream=4)
    sd = data[int(rng.integers(0, len(data)))]
    du, dv = (int(x) for x in rng.integers(-tl.origin_shift_cells, tl.origin_shift_cells + 1, 2))
    M, N = shift_map(sd.key_M, sd.key_N, du, dv)
    origin = (sd.origin_xy[0] + du * sd.cell_size, sd.origin_xy[1] + dv * sd.cell_size)
    pick = rng.choice(len(sd.query_M), size=tl.batch, replace=len(sd.query_M) < tl.batch)
    if ctx.is_distributed:
        pick = pick[slice(*shard_range(tl.batch, ctx.rank, ctx.world_size))]
    key, log_prob = forward(M, N, origin, sd.cell_size, sd.query_M[pick], sd.query_N[pick])
    box_origin = (origin[0] + key.box[0] * sd.cell_size, origin[1] + key.box[1] * sd.cell_size)
    target = pose_target(sd.query_xya[pick], box_origin, sd.cell_size, tuple(log_prob.shape[1:]),
                         tl.target_sigma_cells).to(log_prob.device)
    top1 = top1_within(log_prob, sd.query_xya[pick], box_origin, sd.cell_size)
    if not ctx.is_distributed:
        loss, used = heatmap_loss(log_prob, target)
        return loss, {"loss": float(loss.detach()), "top1_1m": float(top1.mean()), "used": used}
    ce_sum, used = heatmap_loss_sum(log_prob, target)
    totals = all_reduce_sum(torch.tensor([float(ce_sum.detach()), used, float(top1.sum())], dtype=torch.float64),
                            ctx)
    all_used = int(round(float(totals[1])))
    loss = ce_sum * (ctx.world_size / max(all_used, 1))
    return loss, {"loss": float(totals[0]) / all_used if all_used else 0.0, "top1_1m": float(totals[2]) / tl.batch,
                  "used": all_used}


@torch.no_grad()
def evaluate(net: LocalizationNet, data: list[SceneData]) -> dict[str, float]:
    """Top-1 accuracy within 1 m (and 0.5 m) of the held-out queries on each scene's unshifted key map."""
    hits1, hits05 = [], []
    for sd in data:
        if len(sd.eval_M) == 0:
            continue
        key = net.key_map(sd.key_M, sd.key_N, sd.origin_xy, sd.cell_size)
        lp = net(key, sd.eval_M, sd.eval_N)
        hits1.append(top1_within(lp, sd.eval_xya, sd.origin_xy, sd.cell_size, 1.0))
        hits05.append(top1_within(lp, sd.eval_xya, sd.origin_xy, sd.cell_size, 0.5))
    if not hits1:
        return {"heldout_queries": 0, "heldout_top1_1m": float("nan"), "heldout_top1_0.5m": float("nan")}
    h1, h05 = np.concatenate(hits1), np.concatenate(hits05)
    return {"heldout_queries": int(len(h1)), "heldout_top1_1m": round(float(h1.mean()), 4),
            "heldout_top1_0.5m": round(float(h05.mean()), 4)}


CHECKPOINT_SECTIONS = {"model": ModelConfig, "localizer": LocalizerConfig, "train_localizer": TrainLocalizerConfig,
                       "data": DataConfig, "synthetic": SyntheticConfig}
"""The config classes of :func:`checkpoint_config`'s sections (saved ones are read with their defaults)."""


def checkpoint_config(cfg: Config, method: str) -> dict[str, Any]:
    variant, rotation = method_variant(cfg, method)
    return {"data_seed": cfg.data_seed, "train_seed": cfg.train_seed, "method": method, "variant": variant.tag,
            "rotation": rotation, "model": to_dict(cfg.model), "localizer": to_dict(cfg.localizer),
            "train_localizer": to_dict(cfg.train_localizer),
            "data": to_dict(cfg.data), "synthetic": to_dict(cfg.synthetic)}


def train_localizer(cfg: Config, method: str, scenes: Sequence[SceneFrames], encoder: MapEncoder, model_path: Path,
                    checkpoint_path: Path, stop_after: int | None = None,
                    ctx: DistContext | None = None) -> dict[str, Any]:
    """Train one localizer on ``scenes`` with the frozen ``encoder``; resume from a compatible checkpoint.

    Writes ``model_path`` when all ``train_localizer.steps`` are done; returns a summary with the history.
    ``stop_after`` ends the run after that many steps (tests use it to simulate a kill).  Runs on
    ``cfg.device`` (``auto``: a GPU when present); the saved weights are the same either way up to float
    tolerance, and load on any device.  ``ctx`` (:func:`rnr.training.distributed.distributed`): this process's
    rank and device under torchrun; every process returns the same summary and only rank 0 writes files.

    The run holds the checkpoint's lock file (:func:`rnr.training.checkpoint.checkpoint_lock`, on rank 0):
    a second run on the same checkpoint refuses to start.  A damaged checkpoint is refused, not resumed
    (:func:`rnr.training.checkpoint.resumable_checkpoint`); one of another configuration starts afresh.
    """
    with checkpoint_lock(checkpoint_path, enabled=ctx is None or ctx.is_main):
        return _train_localizer(cfg, method, scenes, encoder, model_path, checkpoint_path, stop_after, ctx)


def _train_localizer(cfg: Config, method: str, scenes: Sequence[SceneFrames], encoder: MapEncoder, model_path: Path,
                     checkpoint_path: Path, stop_after: int | None, ctx: DistContext | None) -> dict[str, Any]:
    """:func:`train_localizer`'s run, under its checkpoint lock."""
    lc, tl = cfg.localizer, cfg.train_localizer
    device = ctx.device if ctx is not None else resolve_device(cfg.device)
    ctx = ctx or DistContext(device=device)
    say = print if ctx.is_main else (lambda *_: None)
    variant, rotation = method_variant(cfg, method)
    if (encoder.weight, encoder.pe) != (variant.weight, variant.pe):
        raise ValueError(f"method {method} needs the {variant.tag} encoder, got weight={encoder.weight}, "
                         f"pe={encoder.pe}")
    encoder = encoder.to(device).eval().requires_grad_(False)
    t_prep = time.perf_counter()
    prep_rng = np.random.default_rng(np.random.SeedSequence([cfg.train_seed, 4, 0]))
    turns = [2 * math.pi * k / tl.key_rotations for k in range(1, tl.key_rotations)]
    data, train_data = [], []
    for s in tqdm(scenes, desc=f"prepare {method}", unit="scene", disable=not ctx.is_main):
        data.append(prepare_scene(encoder, s, cfg, prep_rng))
        train_data += [data[-1]] + [rotated_scene(encoder, s, data[-1], t, cfg.model.map) for t in turns]
    prep_seconds = time.perf_counter() - t_prep
    torch.manual_seed(cfg.train_seed)
    net = LocalizationNet(lc, encoder.latent_dim, rotation).to(device)
    optimizer = torch.optim.Adam(net.parameters(), lr=tl.lr)
    modules = {"net": net}
    ck_cfg = checkpoint_config(cfg, method)
    history: list[dict[str, float]] = []
    start = 0
    blob = resumable_checkpoint(checkpoint_path, ck_cfg, CHECKPOINT_SECTIONS, f"train_localizer[{method}]", say)
    if blob is not None:
        restore(blob, modules, optimizer)  # load_state_dict copies the CPU-read state onto the net's device
        start, history = blob["step"], blob["history"]
        say(f"train_localizer[{method}]: resuming from step {start} ({checkpoint_path})")
    end = tl.steps if stop_after is None else min(tl.steps, start + stop_after)
    warmup = min(tl.warmup_steps, tl.steps // 4)
    t0 = time.perf_counter()
    forward: torch.nn.Module = StepForward(net)
    if ctx.is_distributed:
        forward = DistributedDataParallel(forward, device_ids=None)
    bar = tqdm(range(start, end), desc=f"train localizer {method}", unit="step", initial=start, total=tl.steps,
               disable=not ctx.is_main)
    for step in bar:
        net.train()
        loss, stats = training_step(net, train_data, tl, cfg.train_seed, step, ctx, forward)
        if not torch.isfinite(loss):
            raise FloatingPointError(f"train_localizer[{method}]: loss is {float(loss)} at step {step}")
        lr = tl.lr * warmup_cosine(step, tl.steps, warmup, tl.lr_final_ratio)
        for group in optimizer.param_groups:
            group["lr"] = lr
        optimizer.zero_grad(set_to_none=True)
        if stats["used"] > 0 or ctx.is_distributed:  # every process joins DDP's reduction
            loss.backward()
        if stats["used"] > 0:
            if tl.grad_clip > 0:
                stats["grad_norm"] = float(torch.nn.utils.clip_grad_norm_(net.parameters(), tl.grad_clip))
            optimizer.step()
        stats["lr"] = lr
        if tl.validate_every and (step + 1) % tl.validate_every == 0 and step + 1 < tl.steps:
            net.eval()
            stats.update({k: v for k, v in evaluate(net, data).items() if k != "heldout_queries"})
        history.append({"step": step, **stats})
        if step % 10 == 0:
            bar.set_postfix(loss=f"{stats['loss']:.3f}", top1=f"{stats['top1_1m']:.2f}")
        if ctx.is_main and ((step + 1) % tl.checkpoint_every == 0 or step + 1 == end):
            save_checkpoint(checkpoint_path, step + 1, modules, optimizer, history, ck_cfg)
    seconds = time.perf_counter() - t0
    finished = end == tl.steps
    if finished and ctx.is_main:
        save_localizer(model_path, net, method, variant, lc)
    barrier(ctx)  # the files exist before any process returns
    done = max(end - start, 1)
    head = history[:max(1, len(history) // 10)]
    tail = history[-max(1, len(history) // 10):]
    summary = {
        "method": method, "variant": variant.tag, "rotation": rotation, "rotate_features": lc.rotate_features,
        "device": str(device), "threads": torch.get_num_threads(), "processes": ctx.world_size,
        "steps": len(history), "seconds": round(seconds, 1), "seconds_per_step": round(seconds / done, 4),
        "prepare_seconds": round(prep_seconds, 1),
        "first_loss": round(float(np.mean([h["loss"] for h in head])), 5) if history else float("nan"),
        "final_loss": round(float(np.mean([h["loss"] for h in tail])), 5) if history else float("nan"),
        "train_top1_1m": round(float(np.mean([h["top1_1m"] for h in tail])), 4) if history else float("nan"),
        "skipped_queries": int(sum(tl.batch - h["used"] for h in history)),
        "history": history,
    }
    if finished:
        net.eval()
        summary.update(evaluate(net, data))
    return summary


def load_encoder(cfg: Config, method: str, path: Path) -> MapEncoder:
    """The frozen encoder of a method's autoencoder variant, from its model file ``path``."""
    variant, _ = method_variant(cfg, method)
    encoder = load_model(path, cfg.model, variant).encoder
    return encoder.eval().requires_grad_(False)

