"""RNR-Map's optimisation-based tracking (the baseline of Tables II-III).

From the odometry-propagated pose, (x, y, alpha) is refined by Adam for ``cfg.iterations`` steps per frame
on ``L1(colour) + depth_weight * L1(depth)`` of ``cfg.rays`` random rendered rays; gradients flow through
``pose_matrix_torch`` and the renderer into the ray origins and directions (the map and renderer are
frozen).  The lowest-loss pose seen in the iterations is kept.  The start pose comes from outside
(``reset(initial)``; in the pipeline the correlation localizer gives it).
"""

from __future__ import annotations

import math
import time

import numpy as np
import torch

from rnr.baselines.rays import pixel_directions, pose_rays
from rnr.baselines.render_map import RenderMap
from rnr.config import OptimConfig
from rnr.localization.api import Estimate, check_odometry
from rnr.localization.pose import CameraTilt, apply_delta, wrap_angle


class OptimTracking:
    """Photometric pose tracking behind the ``Localizer`` interface.

    ``scene`` the renderer and latent map; ``K`` [3, 3] intrinsics of the frames; ``tilt`` the known camera
    height / pitch / roll; ``max_depth_m`` depth beyond it (or 0 / non-finite) is not used in the loss.
    """

    def __init__(self, cfg: OptimConfig, scene: RenderMap, K: np.ndarray, tilt: CameraTilt,
                 seed: int = 0, max_depth_m: float = 10.0):
        self.cfg = cfg
        self.scene = scene
        self.K = torch.as_tensor(np.asarray(K, dtype=np.float64))
        if self.K.shape != (3, 3):
            raise ValueError(f"OptimTracking: K must be [3, 3], got {tuple(self.K.shape)}")
        self.tilt = tilt
        self.max_depth_m = float(max_depth_m)
        self.seed = int(seed)
        self.reset()

    def reset(self, initial: np.ndarray | None = None) -> None:
        """Start tracking from ``initial`` (x, y, alpha); without one, ``step`` refuses to run."""
        self.generator = torch.Generator().manual_seed(self.seed)
        if initial is None:
            self.pose = None
            return
        start = np.asarray(initial, dtype=np.float64)
        if start.shape != (3,) or not np.isfinite(start).all():
            raise ValueError(f"OptimTracking.reset: initial must be a finite (x, y, alpha), got {initial!r}")
        self.pose = start.copy()

    def _loss(self, xya: torch.Tensor, tilt: CameraTilt, dirs_cam: torch.Tensor, z_scale: torch.Tensor,
              target_rgb: torch.Tensor, target_depth: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        origins, dirs = pose_rays(xya[None], tilt, dirs_cam)
        out = self.scene.render(origins, dirs, z_scale)
        loss = (out["rgb"] - target_rgb).abs().mean()
        if self.cfg.depth_weight > 0 and bool(valid.any()):
            loss = loss + self.cfg.depth_weight * (out["depth"][valid] - target_depth[valid]).abs().mean()
        return loss

    def step(self, rgb: np.ndarray, depth: np.ndarray, odometry_delta: np.ndarray | None,
             tilt: CameraTilt | None = None) -> Estimate:
        """One RGB-D frame (``rgb`` [H, W, 3] uint8, ``depth`` [H, W] float32 m at ``K``) -> the refined pose."""
        t0 = time.perf_counter()
        d = check_odometry(odometry_delta)
        if self.pose is None:
            raise ValueError("OptimTracking.step: no start pose; call reset(initial) with the initial (x, y, alpha)")
        if d is not None:
            self.pose = apply_delta(self.pose, d)
        cfg, tilt = self.cfg, tilt or self.tilt
        colour = torch.as_tensor(np.asarray(rgb)).reshape(-1, 3).to(torch.float32) / 255.0
        dep = torch.as_tensor(np.asarray(depth, dtype=np.float32)).reshape(-1)
        H, W = np.asarray(rgb).shape[:2]
        if dep.shape[0] != H * W:
            raise ValueError(f"OptimTracking.step: depth {np.asarray(depth).shape} does not match rgb {(H, W)}")
        ok = torch.isfinite(dep) & (dep > 0) & (dep <= self.max_depth_m)
        dep = torch.where(ok, dep, 0.0)
        xya = torch.tensor(self.pose, dtype=torch.float64, requires_grad=True)
        optimiser = torch.optim.Adam([xya], lr=cfg.lr)
        best_loss, best = math.inf, self.pose.copy()
        for _ in range(cfg.iterations):
            pixels = torch.randint(0, H * W, (cfg.rays,), generator=self.generator)
            dirs_cam, z_scale = pixel_directions(self.K, pixels, W)
            loss = self._loss(xya, tilt, dirs_cam, z_scale, colour[pixels], dep[pixels], ok[pixels])
            if loss.item() < best_loss:
                best_loss, best = loss.item(), xya.detach().numpy().copy()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        best[2] = float(wrap_angle(best[2]))
        self.pose = best
        self.last_loss = best_loss
        return Estimate(x=float(best[0]), y=float(best[1]), yaw=float(best[2]), converged=True,
                        ms=(time.perf_counter() - t0) * 1e3)
