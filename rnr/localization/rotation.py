"""Rotating query maps to R yaw hypotheses: the plain rotation of RNR-Map and the weighted rotation of eq. 8.

Rotation r is the hypothesis "camera yaw = theta_r = 2 pi r / R".  The query map is egocentric (camera
at the centre of cell (c, c), heading +x); rotated by theta_r it is expressed in world-aligned axes, so
output cell (u, v) at offset d = (u - c, v - c) from the camera reads the query at c + Rot(-theta_r) d,
bilinearly (``F.grid_sample``, zeros outside), all R at once as one batch.

* plain (original RNR-Map): rotate M_q itself; a rotated cell is valid where the rotated N_q > 0.
* weighted (RNR-Map++, eq. 8): M_q,r = rot_r(M_q * N_q) / rot_r(N_q), so a cell's weight decides how
  much its latent counts when neighbouring cells are blended.

Both apply unchanged to F_q's output features in place of M_q (``localization.rotate_features``).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from rnr.localization.query import camera_cell
from rnr.mapping import weighted_map

ROTATIONS = ("plain", "weighted")


def rotation_angles(R: int) -> Tensor:
    """theta_r = 2 pi r / R [R] float64 (radians)."""
    return torch.arange(R, dtype=torch.float64) * (2 * math.pi / R)


@functools.lru_cache(maxsize=16)
def _sampling_grid(R: int, w: int) -> Tensor:
    theta = rotation_angles(R).view(R, 1, 1)
    c = camera_cell(w)
    du, dv = torch.meshgrid(torch.arange(w, dtype=torch.float64) - c, torch.arange(w, dtype=torch.float64) - c,
                            indexing="ij")
    us = c + torch.cos(theta) * du + torch.sin(theta) * dv  # [R, w, w] source row (x axis)
    vs = c - torch.sin(theta) * du + torch.cos(theta) * dv  # source column (y axis)
    # grid_sample: last dim (x, y) = (column, row), normalised with align_corners=False
    return torch.stack([(2 * vs + 1) / w - 1, (2 * us + 1) / w - 1], dim=-1).float()


def sampling_grid(R: int, w: int, device: torch.device | str = "cpu") -> Tensor:
    """The grid_sample grid [R, w, w, 2] of the R rotations about the camera cell of a w x w window."""
    return _sampling_grid(R, w).to(device)


def rotate(x: Tensor, R: int) -> Tensor:
    """Bilinear rotations of ``x`` [B, C, w, w] to the R hypotheses -> [B, R, C, w, w] (zeros outside)."""
    b, ch, w, w2 = x.shape
    if w != w2:
        raise ValueError(f"rotate: query maps must be square, got {tuple(x.shape)}")
    grid = sampling_grid(R, w, x.device).to(x.dtype)
    xr = x.unsqueeze(1).expand(b, R, ch, w, w).reshape(b * R, ch, w, w)
    out = F.grid_sample(xr, grid.repeat(b, 1, 1, 1), mode="bilinear", padding_mode="zeros", align_corners=False)
    return out.view(b, R, ch, w, w)


def weighted_rotation(M: Tensor, N: Tensor, R: int) -> tuple[Tensor, Tensor]:
    """Eq. 8: ``M`` [B, C, w, w], weights ``N`` [B, w, w] ->
    (M_r = rot(M*N) / rot(N) [B, R, C, w, w], N_r [B, R, w, w]).

    M_r is 0 where N_r = 0 (nothing observed nearby)."""
    rotated = rotate(torch.cat([M * N.unsqueeze(1), N.unsqueeze(1)], dim=1), R)
    N_r = rotated[:, :, -1]
    return weighted_map(rotated[:, :, :-1], N_r), N_r


def plain_rotation(M: Tensor, N: Tensor, R: int) -> tuple[Tensor, Tensor]:
    """The original RNR-Map's rotation: (rot(M) [B, R, C, w, w], rot(N) [B, R, w, w]) (valid where rot(N) > 0)."""
    rotated = rotate(torch.cat([M, N.unsqueeze(1)], dim=1), R)
    return rotated[:, :, :-1], rotated[:, :, -1]


def rotate_queries(M: Tensor, N: Tensor, R: int, mode: str) -> tuple[Tensor, Tensor]:
    """``weighted_rotation`` or ``plain_rotation`` by name (``mode`` in ROTATIONS)."""
    if mode == "weighted":
        return weighted_rotation(M, N, R)
    if mode == "plain":
        return plain_rotation(M, N, R)
    raise ValueError(f"unknown rotation {mode!r}; expected one of {ROTATIONS}")


def rotate_reference(x: np.ndarray, theta: float) -> np.ndarray:
    """One rotation written as loops: ``x`` [C, w, w] -> [C, w, w], bilinear between cell centres, zeros outside.

    The reference :func:`rotate` is held to (slow; small windows only)."""
    ch, w, _ = x.shape
    c = camera_cell(w)
    out = np.zeros_like(x, dtype=np.float64)
    ct, st = math.cos(theta), math.sin(theta)
    for u in range(w):
        for v in range(w):
            us = c + ct * (u - c) + st * (v - c)
            vs = c - st * (u - c) + ct * (v - c)
            u0, v0 = math.floor(us), math.floor(vs)
            for uu, wu in ((u0, 1 - (us - u0)), (u0 + 1, us - u0)):
                for vv, wv in ((v0, 1 - (vs - v0)), (v0 + 1, vs - v0)):
                    if 0 <= uu < w and 0 <= vv < w:
                        out[:, u, v] += wu * wv * x[:, uu, vv]
    return out
