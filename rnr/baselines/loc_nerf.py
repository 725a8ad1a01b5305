"""Loc-NeRF (Maggio et al., ICRA 2023) on this project's renderer: Monte Carlo localization whose particle
weights come from rendering (the baseline of Table II).

Per frame (the published algorithm, reimplemented; its quirks are not copied):

1. predict: the body-frame odometry applied in each particle's frame plus Gaussian noise, the noise
   annealed (/2 once the particles' spread is below ``anneal_halve_m``, /4 below ``anneal_quarter_m``);
2. convergence protection: the first ``jitter_particles`` particles' positions jitter by +-``jitter_m``;
3. one random set of ``batch_pixels`` pixels of the image down-sampled by ``downsample``, shared by
   all particles, rendered from every particle pose (``MapRenderer.render_rays``, the scene's RNR-Map++);
4. ``w = MSE^-power`` over those pixels' colours, normalised; the estimate is the weighted mean
   position and the circular mean yaw;
5. multinomial resampling every step; the first time the spread falls below ``anneal_halve_m``
   the particle count is cut to ``min_particles`` (one way).

The state is 3-DoF (x, y, alpha) with the known tilt, as ours; depth is not used.  Without a known
start pose the particles are uniform over the free space (``min(max_particles, particles_per_m2 *
area)``, yaw uniform), otherwise uniform within +-``init_xy_m`` / +-``init_yaw_deg`` of the pose.
"""

from __future__ import annotations

import math
import time

import numpy as np
import torch
from torch import Tensor

from rnr.baselines.rays import downsample_image, pixel_directions, pose_rays
from rnr.baselines.render_map import RenderMap
from rnr.config import LocNerfConfig
from rnr.localization.api import Estimate, check_odometry
from rnr.localization.particle_filter import weighted_pose_stats
from rnr.localization.pose import CameraTilt, apply_delta, wrap_angle


def free_space_mask(free_space: Tensor | np.ndarray, scene: RenderMap) -> Tensor:
    """A bool mask [U, V] of the map grid: ``free_space`` is either that mask or candidate positions [M, 2] (m),
    whose cells are marked."""
    U, V = scene.latents.shape[1:]
    fs = torch.as_tensor(np.asarray(free_space))
    if fs.dtype == torch.bool:
        if tuple(fs.shape) != (U, V):
            raise ValueError(f"free-space mask {tuple(fs.shape)} does not match the map grid {(U, V)}")
        return fs.clone()
    if fs.dim() != 2 or fs.shape[1] != 2:
        raise ValueError(f"free space must be a bool mask [U, V] or positions [M, 2], got {tuple(fs.shape)}")
    cells = torch.floor((fs.double() - torch.tensor(scene.origin_xy, dtype=torch.float64)) / scene.cell_size).long()
    keep = (cells[:, 0] >= 0) & (cells[:, 0] < U) & (cells[:, 1] >= 0) & (cells[:, 1] < V)
    mask = torch.zeros(U, V, dtype=torch.bool)
    mask[cells[keep, 0], cells[keep, 1]] = True
    return mask


class LocNerf:
    """Loc-NeRF behind the ``Localizer`` interface.

    ``scene`` the renderer and latent map; ``K`` [3, 3] intrinsics of the images given to :meth:`step`;
    ``tilt`` the known camera height / pitch / roll (a ``step`` may override it); ``free_space`` a bool
    mask [U, V] on the map grid or candidate positions [M, 2] (default: the map's observed cells);
    ``seed`` makes the run deterministic (``reset`` restarts the random stream).
    """

    def __init__(self, cfg: LocNerfConfig, scene: RenderMap, K: np.ndarray, tilt: CameraTilt,
                 free_space: Tensor | np.ndarray | None = None, seed: int = 0):
        self.cfg = cfg
        self.scene = scene
        self.K = np.asarray(K, dtype=np.float64)
        if self.K.shape != (3, 3):
            raise ValueError(f"LocNerf: K must be [3, 3], got {self.K.shape}")
        self.tilt = tilt
        self.free = free_space_mask(scene.observed if free_space is None else free_space, scene)
        if not self.free.any():
            raise ValueError("LocNerf: the free-space mask has no cell")
        self.seed = int(seed)
        self.reset()

    @property
    def free_area_m2(self) -> float:
        return float(self.free.sum()) * self.scene.cell_size ** 2

    def reset(self, initial: np.ndarray | None = None) -> None:
        """Particles uniform over the free space (global), or around a known ``initial`` (x, y, alpha)."""
        cfg = self.cfg
        self.generator = torch.Generator().manual_seed(self.seed)
        g = self.generator
        if initial is None:
            n = int(min(cfg.max_particles, max(1, round(cfg.particles_per_m2 * self.free_area_m2))))
            cells = torch.nonzero(self.free)  # [C, 2] (u, v)
            pick = cells[torch.randint(0, cells.shape[0], (n,), generator=g)].double()
            xy = torch.tensor(self.scene.origin_xy, dtype=torch.float64) + \
                (pick + torch.rand(n, 2, generator=g, dtype=torch.float64)) * self.scene.cell_size
            yaw = (torch.rand(n, generator=g, dtype=torch.float64) * 2 - 1) * math.pi
        else:
            start = np.asarray(initial, dtype=np.float64)
            if start.shape != (3,) or not np.isfinite(start).all():
                raise ValueError(f"LocNerf.reset: initial must be a finite (x, y, alpha), got {initial!r}")
            n = cfg.max_particles
            u = torch.rand(n, 3, generator=g, dtype=torch.float64) * 2 - 1
            xy = torch.from_numpy(start[:2]) + u[:, :2] * cfg.init_xy_m
            yaw = start[2] + u[:, 2] * math.radians(cfg.init_yaw_deg)
        self.particles = torch.cat([xy, wrap_angle(yaw)[:, None]], dim=1)  # [P, 3]
        self.weights = torch.full((n,), 1.0 / n, dtype=torch.float64)
        self.noise_scale = 1.0
        self.cut_done = False

    @property
    def spread(self) -> float:
        """Norm of the std of the particle positions (m), Loc-NeRF's annealing signal."""
        return float(self.particles[:, :2].std(dim=0, unbiased=False).norm())

    def _predict(self, delta: np.ndarray | None) -> None:
        cfg, g, n = self.cfg, self.generator, self.particles.shape[0]
        if delta is not None:
            std = torch.tensor([cfg.motion_noise_xy, cfg.motion_noise_xy, math.radians(cfg.motion_noise_yaw_deg)],
                               dtype=torch.float64) * self.noise_scale
            noisy = torch.from_numpy(delta) + torch.randn(n, 3, generator=g, dtype=torch.float64) * std
            self.particles = apply_delta(self.particles, noisy)
        j = min(cfg.jitter_particles, n)
        if j > 0 and cfg.jitter_m > 0:
            self.particles[:j, :2] += (torch.rand(j, 2, generator=g, dtype=torch.float64) * 2 - 1) * cfg.jitter_m

    def particle_log_weights(self, rgb: np.ndarray, poses: Tensor, tilt: CameraTilt | None = None) -> Tensor:
        """Unnormalised log weights [P] = -power * log MSE of poses [P, 3] on one shared random pixel batch."""
        cfg = self.cfg
        img, Kd = downsample_image(rgb, self.K, cfg.downsample)
        Hd, Wd = img.shape[:2]
        b = min(cfg.batch_pixels, Hd * Wd)
        pixels = torch.randperm(Hd * Wd, generator=self.generator)[:b]
        dirs_cam, _ = pixel_directions(Kd, pixels, Wd)
        target = img.reshape(-1, 3)[pixels]  # [B, 3]
        with torch.no_grad():
            origins, dirs = pose_rays(poses.to(torch.float64), tilt or self.tilt, dirs_cam)
            out = self.scene.render(origins, dirs)
        mse = ((out["rgb"].view(poses.shape[0], b, 3).double() - target.double()) ** 2).mean(dim=(1, 2))
        return -cfg.power * torch.log(mse.clamp_min(1e-12))

    def step(self, rgb: np.ndarray, depth: np.ndarray, odometry_delta: np.ndarray | None,
             tilt: CameraTilt | None = None) -> Estimate:
        """One colour frame (``rgb`` [H, W, 3] uint8 at ``K``; ``depth`` unused) -> the weighted-mean estimate."""
        t0 = time.perf_counter()
        cfg = self.cfg
        self._predict(check_odometry(odometry_delta))
        log_w = self.particle_log_weights(rgb, self.particles, tilt)
        self.weights = torch.softmax(log_w, dim=0)
        mean, cov = weighted_pose_stats(self.particles, self.weights)
        weighted_spread = math.sqrt(max(cov[0, 0] + cov[1, 1], 0.0))
        n = self.particles.shape[0]
        idx = torch.multinomial(self.weights, n, replacement=True, generator=self.generator)
        self.particles = self.particles[idx]
        spread = self.spread
        if spread < cfg.anneal_halve_m and not self.cut_done:
            self.cut_done = True
            self.particles = self.particles[:min(cfg.min_particles, n)]  # iid draws: a random subset
        self.noise_scale = 0.25 if spread < cfg.anneal_quarter_m else 0.5 if spread < cfg.anneal_halve_m else 1.0
        m = self.particles.shape[0]
        self.weights = torch.full((m,), 1.0 / m, dtype=torch.float64)
        return Estimate(x=float(mean[0]), y=float(mean[1]), yaw=float(mean[2]), covariance=cov,
                        converged=weighted_spread < cfg.anneal_halve_m, ms=(time.perf_counter() - t0) * 1e3)
