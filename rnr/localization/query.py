"""The query map M_q (Section III-B / IV-B): one RGB-D frame registered in its gravity-aligned egocentric frame.

The camera stands at the centre of cell ``(c, c)``, ``c = window // 2``, of a ``window x window`` grid of
the global map's cell size, heading +x; its height, pitch and roll are known (``CameraTilt``), so its
egocentric pose is ``pose_matrix((0, 0, 0), tilt)``.  The query map is then exactly what F_reg writes
for that pose (``rnr.mapping.register_frames``): running sums S, N and M = S / N.  Putting the camera at a
cell *centre* makes the rotations about it map the camera cell onto itself (``rotation.py``) and lets the
correlation align that cell with a key cell (``correlation.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from rnr.config import MapConfig
from rnr.localization.pose import CameraTilt, pose_matrix
from rnr.mapping import MapEncoder, MapGrid, register_frames, weighted_map


def camera_cell(window: int) -> int:
    """Index c of the camera's cell (c, c) in a query window of ``window`` cells."""
    return window // 2


def query_grid(window: int, cell_size: float) -> MapGrid:
    """The egocentric grid: camera (world origin) at the centre of cell (c, c)."""
    corner = -(camera_cell(window) + 0.5) * cell_size
    return MapGrid(origin_xy=(corner, corner), size=window, cell_size=cell_size)


def egocentric_poses(tilts: list[CameraTilt]) -> Tensor:
    """Camera-to-world poses [B, 4, 4] float32 at (x, y, alpha) = (0, 0, 0) with each frame's known tilt."""
    return torch.from_numpy(np.stack([pose_matrix(np.zeros(3), t) for t in tilts]).astype(np.float32))


@dataclass
class QueryMap:
    """Query maps of a batch: sums ``S`` [B, D, w, w], ``N`` [B, w, w], latents ``M`` = S / N [B, D, w, w]."""

    S: Tensor
    N: Tensor
    M: Tensor

    @property
    def observed(self) -> Tensor:
        """[B, w, w] float 1 where N > 0."""
        return (self.N > 0).to(self.M.dtype)


def query_map(encoder: MapEncoder, rgb: Tensor, depth: Tensor, K: Tensor, tilts: list[CameraTilt], window: int,
              map_cfg: MapConfig) -> QueryMap:
    """Register query frames egocentrically: ``rgb`` [B, 3, H, W] in [0, 1], ``depth`` [B, H, W] metres,
    ``K`` [3, 3], one ``CameraTilt`` per frame -> :class:`QueryMap` on ``query_grid(window, map_cfg.cell_size)``.

    Gradients flow into the encoder if it requires them (the localizer keeps it frozen).
    """
    if rgb.ndim != 4 or depth.ndim != 3 or rgb.shape[0] != depth.shape[0] or rgb.shape[2:] != depth.shape[1:]:
        raise ValueError(f"query_map: rgb {tuple(rgb.shape)} must be [B, 3, H, W] and depth {tuple(depth.shape)} "
                         "[B, H, W] of the same frames")
    if len(tilts) != rgb.shape[0]:
        raise ValueError(f"query_map: {len(tilts)} tilts for {rgb.shape[0]} frames")
    grid = query_grid(window, map_cfg.cell_size)
    local = register_frames(encoder, rgb, depth, K, egocentric_poses(tilts).to(rgb.device), grid, map_cfg)
    return QueryMap(S=local.S, N=local.N, M=weighted_map(local.S, local.N))
