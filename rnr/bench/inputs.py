"""Inputs of the benchmarks, built from the configuration alone (no pipeline outputs are read).

One synthetic scene (``make_scene(cfg.synthetic, cfg.data_seed)``) and a camera walk through it, rendered
noise-free directly at the resized camera (fx = fy = ``resize.focal``; 137 x 102 by default), which is
what every component after ``resize`` sees.  Models are freshly initialised with the seed: run
times do not depend on trained weights (no component stops early on what its weights say).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from rnr.config import Config
from rnr.data.resize import map_frame_indices, resized_camera
from rnr.data.synthetic import Scene, intrinsics_matrix, make_scene, make_trajectory
from rnr.mapping import GlobalMap, MapEncoder, MapGrid, grid_for_scene, register_frames

UNTRAINED_NOTE = "freshly initialised (untrained) weights: run time does not depend on trained weights"


@dataclass
class BenchInputs:
    """A scene, ``poses`` [N, 4, 4] along its walk, and the frames at the resized camera.

    ``rgb`` [N, H, W, 3] uint8, ``depth`` [N, H, W] float32 metres (0 = no return), ``K`` [3, 3] and
    ``size`` (W, H) of the resized camera; ``K_full`` / ``full_size`` of the synthetic sensor.
    """

    cfg: Config
    scene: Scene
    poses: np.ndarray
    K_full: np.ndarray
    full_size: tuple[int, int]
    K: np.ndarray
    size: tuple[int, int]
    rgb: np.ndarray
    depth: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.poses)

    @cached_property
    def grid(self) -> MapGrid:
        """The map grid centred on the walk (``model.map.size`` cells a side)."""
        return grid_for_scene(self.poses, self.cfg.model.map)

    def tensors(self, idx: np.ndarray | list[int], device: torch.device) -> tuple[torch.Tensor, ...]:
        """rgb [B, 3, H, W] in [0, 1], depth [B, H, W] m, T_wc [B, 4, 4], K [3, 3] (float32) of frames ``idx``."""
        idx = np.asarray(idx)
        rgb = torch.from_numpy(self.rgb[idx]).permute(0, 3, 1, 2).float().div(255.0)
        depth = torch.from_numpy(self.depth[idx])
        poses = torch.from_numpy(self.poses[idx].astype(np.float32))
        K = torch.from_numpy(self.K.astype(np.float32))
        return rgb.to(device), depth.to(device), poses.to(device), K.to(device)


_CACHE: dict[tuple, BenchInputs] = {}


def bench_inputs(cfg: Config, n_frames: int | None = None) -> BenchInputs:
    """The benchmark scene with ``n_frames`` frames (default: the most of ``cfg.bench.frames``, at
    least 10), cached per configuration within the process."""
    n = max(10, *cfg.bench.frames) if n_frames is None else int(n_frames)
    if n < 1:
        raise ValueError(f"bench_inputs: n_frames must be >= 1, got {n}")
    key = (repr(cfg.synthetic), repr(cfg.resize), repr(cfg.model.map), cfg.data_seed, n)
    if key not in _CACHE:
        _CACHE[key] = _build(cfg, n)
    return _CACHE[key]


def _build(cfg: Config, n: int) -> BenchInputs:
    syn = dataclasses.replace(cfg.synthetic, frames_per_scene=n)
    scene = make_scene(syn, cfg.data_seed)
    poses = make_trajectory(scene, syn, np.random.default_rng(cfg.data_seed))
    K_full = intrinsics_matrix(syn)
    full_size = (syn.width, syn.height)
    cam = resized_camera(K_full, full_size, cfg.resize.focal, cfg.resize.crop_px)
    w, h = cam.size
    rgb = np.empty((n, h, w, 3), np.uint8)
    depth = np.empty((n, h, w), np.float32)
    for i, T in enumerate(poses):
        rgb[i], depth[i] = scene.render(T, cam.K, w, h)
    depth[depth > cfg.resize.max_depth_m] = 0
    return BenchInputs(cfg, scene, poses, K_full, full_size, cam.K, cam.size, rgb, depth)


def fresh_encoder(cfg: Config, device: torch.device) -> MapEncoder:
    """The proposed variant's encoder (``cfg.weight``, ``cfg.pe``), seeded, untrained, in eval mode."""
    torch.manual_seed(cfg.data_seed)
    return MapEncoder(cfg.model.encoder, weight=cfg.weight, pe=cfg.pe).to(device).eval()


def empty_map(inputs: BenchInputs, device: torch.device) -> GlobalMap:
    """An empty global map on ``inputs.grid``, its sums on ``device``."""
    cfg = inputs.cfg
    u, d = inputs.grid.size, cfg.model.encoder.latent_dim
    return GlobalMap(inputs.grid, cfg.model.map, cfg.weight, cfg.pe, torch.zeros(d, u, u, device=device),
                     torch.zeros(u, u, device=device))


@torch.no_grad()
def build_map(encoder: MapEncoder, inputs: BenchInputs, idx: np.ndarray | list[int], device: torch.device) -> GlobalMap:
    """A global map of frames ``idx`` registered one at a time (as a robot maps)."""
    gmap = empty_map(inputs, device)
    for i in idx:
        rgb, depth, pose, K = inputs.tensors([i], device)
        local = register_frames(encoder, rgb, depth, K, pose, inputs.grid, inputs.cfg.model.map)
        gmap.add(local.S, local.N)
    return gmap


def map_frames(inputs: BenchInputs) -> np.ndarray:
    """The uniformly sampled ``resize.map_fraction`` of the frames that build the benchmark map."""
    return map_frame_indices(inputs.n_frames, inputs.cfg.resize.map_fraction)
