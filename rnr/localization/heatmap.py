"""The 3-DoF pose heatmap H (Section IV-B): a log-probability volume over yaw bins and map cells.

Convention: ``log_prob[r, u, v] = log p(camera in cell (u, v) with yaw alpha_r = 2 pi r / R)``,
log-softmax over all ``R * U * V`` entries (unobserved cells may be ``-inf``).  Cell ``(u, v)`` has
its centre at ``(x0 + (u + 0.5) s, y0 + (v + 0.5) s)`` (the map grid of ``rnr.geometry``), and yaw bin
``r`` covers ``[alpha_r - pi/R, alpha_r + pi/R)``.

The particle filter reads it in two ways: :meth:`Heatmap.lookup` (trilinear interpolation between cell
centres and bin centres, the yaw axis circular) weighs particles; :meth:`Heatmap.sample` draws new
particles from it (initialisation and kidnapped-robot injection).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from rnr.localization.pose import wrap_angle

_PAIR = np.array([0, 1])
"""Offsets of the lower and upper neighbour along one axis."""


@dataclass
class Heatmap:
    """A pose heatmap: ``log_prob`` [R, U, V] float32 log-softmax, the map's origin corner and cell size (m)."""

    log_prob: Tensor  # [R, U, V] float32, log-softmax over all R*U*V (unobserved cells may be -inf)
    origin_xy: tuple[float, float]
    cell_size: float

    def __post_init__(self) -> None:
        if not isinstance(self.log_prob, Tensor) or self.log_prob.dim() != 3 or not self.log_prob.is_floating_point():
            raise ValueError(f"Heatmap.log_prob must be a float tensor [R, U, V], got "
                             f"{getattr(self.log_prob, 'shape', type(self.log_prob))}")
        if min(self.log_prob.shape) < 1:
            raise ValueError(f"Heatmap.log_prob has an empty axis: {tuple(self.log_prob.shape)}")
        if not self.cell_size > 0:
            raise ValueError(f"Heatmap.cell_size must be > 0, got {self.cell_size}")
        self.origin_xy = (float(self.origin_xy[0]), float(self.origin_xy[1]))
        self.cell_size = float(self.cell_size)

    @property
    def R(self) -> int:
        return int(self.log_prob.shape[0])

    @property
    def U(self) -> int:
        return int(self.log_prob.shape[1])

    @property
    def V(self) -> int:
        return int(self.log_prob.shape[2])

    @property
    def angles(self) -> Tensor:
        """Yaw of each bin, ``alpha_r = 2 pi r / R`` [R] (float64, radians)."""
        return torch.arange(self.R, dtype=torch.float64) * (2 * math.pi / self.R)

    def argmax(self) -> np.ndarray:
        """The most probable pose (x, y, alpha) [3] float64: the cell centre and the bin's yaw wrapped to [-pi, pi)."""
        lp = self.log_prob
        flat = int(torch.argmax(torch.where(torch.isnan(lp), torch.full_like(lp, -math.inf), lp)).item())
        r, rem = divmod(flat, self.U * self.V)
        u, v = divmod(rem, self.V)
        x0, y0 = self.origin_xy
        s = self.cell_size
        return np.array([x0 + (u + 0.5) * s, y0 + (v + 0.5) * s, float(wrap_angle(2 * math.pi * r / self.R))])

    def lookup(self, xya: Tensor, log_floor: float) -> Tensor:
        """log H at poses ``xya`` [N, 3] (x, y, alpha) -> [N] (dtype of ``xya``, on the CPU), trilinear in (u, v, r).

        The yaw axis wraps around; a neighbour off the map, ``-inf``, NaN or below ``log_floor`` counts as
        ``log_floor``, so the result is always finite (a non-finite pose gives ``log_floor`` too).

        Computed in NumPy on the CPU as ``floor + sum_c w_c max(H_c - floor, 0)`` over the eight neighbours c,
        with the weight of a neighbour off the map set to 0: some 25 small array operations on the filter's
        1 000 particles, where NumPy's per-operation overhead is a fraction of torch's (measured on a 2-core
        AMD EPYC: 1.6-2.3x faster than the torch version first written, and this form 1.35x faster again than
        a direct NumPy port of it; the loop reference :func:`lookup_reference` holds it equal).
        """
        if xya.dim() != 2 or xya.shape[1] != 3:
            raise ValueError(f"Heatmap.lookup expects poses [N, 3], got {tuple(xya.shape)}")
        if not xya.is_floating_point():
            xya = xya.double()
        R, U, V = self.R, self.U, self.V
        floor = float(log_floor)
        p = xya.detach().cpu().numpy()
        finite = np.isfinite(p).all(axis=1)
        all_finite = bool(finite.all())
        if not all_finite:
            p = np.where(finite[:, None], p, 0.0)
        n = p.shape[0]
        x0, y0 = self.origin_xy
        inv = 1.0 / self.cell_size
        f = p * np.array([inv, inv, R / (2 * math.pi)]) - np.array([x0 * inv + 0.5, y0 * inv + 0.5, 0.0])  # [N, 3]
        f0 = np.floor(f)
        t = f - f0  # [N, 3] fractions towards the upper neighbour
        corner = f0.astype(np.intp)[:, :, None] + _PAIR  # [N, 3, 2] lower and upper neighbour per axis
        inside = corner[:, :2].view(np.uintp) < np.array([[U], [V]], np.uintp)  # [N, 2, 2] (negative: huge)
        uv = corner[:, :2] * inside  # a neighbour off the map reads cell 0, then weighs nothing (below)
        r = corner[:, 2] % R  # [N, 2] circular yaw axis
        w = np.stack([1 - t, t], axis=2)  # [N, 3, 2] linear weights per axis
        w[:, :2] *= inside
        flat = (r * (U * V))[:, None, None, :] + (uv[:, 0] * V)[:, :, None, None] + uv[:, 1, None, :, None]
        val = self.log_prob.detach().cpu().reshape(-1).numpy().take(flat).astype(np.float64)  # [N, 2u, 2v, 2r]
        val -= floor
        np.fmax(val, 0.0, out=val)  # NaN, -inf and anything below the floor add nothing above the floor
        val *= w[:, 0, :, None, None] * w[:, 1, None, :, None]
        val *= w[:, 2, None, None, :]
        out = val.reshape(n, 8).sum(axis=1) + floor  # the eight weights sum to 1: floor + sum w (val - floor)
        if not all_finite:
            out[~finite] = floor
        return torch.from_numpy(out.astype(p.dtype, copy=False))

    def sample(self, n: int, generator: torch.Generator) -> Tensor:
        """Draw ``n`` poses [n, 3] float64 on the CPU (x, y, alpha in [-pi, pi)) with probability exp(log_prob).

        ``generator`` is a CPU generator (the particle filter's) whatever device ``log_prob`` is on.

        A cell and a yaw bin are drawn by probability, then the pose is jittered uniformly inside the
        cell and the bin.  Raises ValueError when no entry has a finite probability.
        """
        if n < 0:
            raise ValueError(f"Heatmap.sample: n must be >= 0, got {n}")
        lp = self.log_prob.detach().reshape(-1).to("cpu", torch.float64)  # the generator and the particles
        lp = torch.where(torch.isnan(lp), torch.full_like(lp, -math.inf), lp)  # live on the CPU
        top = lp.max()
        if not torch.isfinite(top):
            raise ValueError("Heatmap.sample: the heatmap has no entry with a finite log-probability")
        if n == 0:
            return torch.zeros(0, 3, dtype=torch.float64)
        p = torch.exp(lp - top)
        flat = torch.multinomial(p, n, replacement=True, generator=generator)
        r = torch.div(flat, self.U * self.V, rounding_mode="floor")
        rem = flat - r * (self.U * self.V)
        u = torch.div(rem, self.V, rounding_mode="floor")
        v = rem - u * self.V
        jitter = torch.rand(n, 3, generator=generator, dtype=torch.float64)
        x0, y0 = self.origin_xy
        s = self.cell_size
        x = x0 + (u.double() + jitter[:, 0]) * s
        y = y0 + (v.double() + jitter[:, 1]) * s
        a = wrap_angle((r.double() + jitter[:, 2] - 0.5) * (2 * math.pi / self.R))
        return torch.stack([x, y, a], dim=1)


def lookup_reference(heatmap: Heatmap, xya: Tensor, log_floor: float) -> Tensor:
    """Plain loop reference of :meth:`Heatmap.lookup` (one pose, one neighbour at a time) -> [N] float64."""
    R, U, V = heatmap.R, heatmap.U, heatmap.V
    lp = heatmap.log_prob.double()
    x0, y0 = heatmap.origin_xy
    out = []
    for x, y, a in xya.double().tolist():
        if not all(math.isfinite(c) for c in (x, y, a)):
            out.append(float(log_floor))
            continue
        fu = (x - x0) / heatmap.cell_size - 0.5
        fv = (y - y0) / heatmap.cell_size - 0.5
        fr = (a % (2 * math.pi)) * R / (2 * math.pi)
        u0, v0, r0 = math.floor(fu), math.floor(fv), math.floor(fr)
        total = 0.0
        for du in (0, 1):
            for dv in (0, 1):
                for dr in (0, 1):
                    w = ((fu - u0) if du else (1 - (fu - u0))) * ((fv - v0) if dv else (1 - (fv - v0))) * \
                        ((fr - r0) if dr else (1 - (fr - r0)))
                    u, v, r = u0 + du, v0 + dv, (r0 + dr) % R
                    if 0 <= u < U and 0 <= v < V:
                        val = float(lp[r, u, v])
                        if not math.isfinite(val) or val < log_floor:
                            val = float(log_floor)
                    else:
                        val = float(log_floor)
                    total += w * val
        out.append(total)
    return torch.tensor(out, dtype=torch.float64)
