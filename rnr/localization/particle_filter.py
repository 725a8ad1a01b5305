"""Heatmap-weighted particle filter over planar poses (Section IV-B, eq. 9).

Each particle is a pose (x, y, alpha) in the map's world frame (metres, radians; the paper's grid
position (u, v) is the same thing in cells).  Per frame:

* :meth:`ParticleFilter.predict` moves every particle by the body-frame odometry delta, applied in
  the particle's own frame (``rnr.localization.pose.apply_delta``), plus Gaussian noise;
* :meth:`ParticleFilter.update` weighs the particles by the correlation localizer's heatmap,
  ``log w += tau * log H(x, y, alpha)`` (trilinear lookup, a floor off the map), normalises, keeps the
  AMCL running means w_slow / w_fast of the average likelihood, injects particles drawn from the
  current heatmap with probability ``max(0, 1 - w_fast / w_slow)`` (kidnapped-robot recovery) and
  resamples systematically when ``N_eff = 1 / sum w^2`` falls below ``resample_ratio * N``; with
  ``recovery`` off it never injects (ROS AMCL's default, ``recovery_alpha_slow = recovery_alpha_fast = 0``:
  for a robot whose start is known and that is not carried off);
* :meth:`ParticleFilter.estimate` is eq. 9: the weighted mean position and
  ``alpha = atan2(sum w sin alpha, sum w cos alpha)``, with a covariance.  With ``estimate: cluster``
  eq. 9 runs over the heaviest cluster only (:func:`heaviest_cluster`), as ROS AMCL publishes the mean of
  its heaviest cluster: while the particles still hold several modes (the first frames, after an
  injection) the mean of all of them lies between the modes, in a place none of them supports.

Everything runs in float64 on the CPU with one seeded ``torch.Generator``: a filter built with the same
seed and fed the same inputs gives the same particles.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import torch
from torch import Tensor

from rnr.config import ParticleFilterConfig
from rnr.localization.api import Estimate, check_odometry
from rnr.localization.heatmap import Heatmap
from rnr.localization.pose import apply_delta, wrap_angle


def effective_sample_size(weights: Tensor) -> float:
    """N_eff = 1 / sum w^2 of normalised ``weights`` [N]."""
    return float(1.0 / (weights ** 2).sum())


def systematic_resample(weights: Tensor, u0: float) -> Tensor:
    """Low-variance resampling: indices [N] (int64) of normalised ``weights`` [N] at positions (m + u0) / N.

    ``u0`` in [0, 1) is the single random offset; index m is the first i with cdf[i] > (m + u0) / N, where
    cdf = cumsum(weights) / sum(weights) (so a zero weight is never drawn).
    """
    n = weights.shape[0]
    cdf = torch.cumsum(weights.double(), dim=0)
    cdf = cdf / cdf[-1]
    positions = (torch.arange(n, dtype=torch.float64) + float(u0)) / n
    return torch.searchsorted(cdf, positions, right=True).clamp_max(n - 1)


def systematic_resample_reference(weights: Tensor, u0: float) -> Tensor:
    """Plain loop reference of :func:`systematic_resample` (Probabilistic Robotics' low-variance sampler)."""
    w = weights.double().tolist()
    n = len(w)
    cdf, c = [], 0.0
    for wi in w:
        c += wi
        cdf.append(c)
    cdf = [ci / cdf[-1] for ci in cdf]
    out, i = [], 0
    for m in range(n):
        position = (m + float(u0)) / n
        while position >= cdf[i] and i < n - 1:
            i += 1
        out.append(i)
    return torch.tensor(out, dtype=torch.int64)


def weighted_pose_stats(particles: Tensor, weights: Tensor) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 9 over particles [N, 3] and normalised weights [N] -> (mean (x, y, alpha) [3], covariance [3, 3]).

    The yaw is the circular mean atan2(sum w sin, sum w cos); its variance is the circular variance
    ``-2 ln |sum w e^{i alpha}|`` (equal to the ordinary variance for a small spread); the cross terms use
    the deviations of alpha wrapped about the mean.
    """
    w = weights.double()
    p = particles.double()
    mx, my = float((w * p[:, 0]).sum()), float((w * p[:, 1]).sum())
    s, c = float((w * torch.sin(p[:, 2])).sum()), float((w * torch.cos(p[:, 2])).sum())
    ma = math.atan2(s, c)
    d = torch.stack([p[:, 0] - mx, p[:, 1] - my, wrap_angle(p[:, 2] - ma)], dim=1)
    cov = ((d * w.unsqueeze(1)).T @ d).numpy()
    resultant = min(max(math.hypot(s, c), 1e-300), 1.0)
    cov[2, 2] = -2.0 * math.log(resultant)
    return np.array([mx, my, ma]), cov


def _cluster_bins(particles: Tensor, cell_m: float, yaw_bins: int) -> Tensor:
    """Integer bins [N, 3] (floor(x / cell), floor(y / cell), yaw bin in [0, yaw_bins)) of particles [N, 3]."""
    p = particles.double()
    ia = torch.floor(torch.remainder(p[:, 2], 2 * math.pi) / (2 * math.pi / yaw_bins)).long() % yaw_bins
    return torch.stack([torch.floor(p[:, 0] / cell_m).long(), torch.floor(p[:, 1] / cell_m).long(), ia], dim=1)


_BLOCK_OFFSETS = torch.tensor([(dx, dy, da) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for da in (-1, 0, 1)])
"""The 27 (dx, dy, dyaw) bin offsets of a block [27, 3], in the order the block sums run."""


def heaviest_cluster(particles: Tensor, weights: Tensor, cell_m: float, yaw_bins: int) -> Tensor:
    """Mask [N] bool of the particles in the heaviest 3 x 3 x 3 block of (x, y, yaw) bins.

    Particles [N, 3] fall into bins of ``cell_m`` metres and ``2 pi / yaw_bins`` (circular); every occupied
    bin is the centre of a block of itself and its 26 neighbours, and the block holding the largest sum of
    ``weights`` [N] wins (ties: the smallest (x, y, yaw) bin).  A block is 3 cells and 3 yaw bins wide, so
    one mode of the pose distribution falls into one block and separate modes into separate ones.  Only
    the occupied bins are touched (sorted keys and ``searchsorted``), so the cost does not grow with the
    particles' spread.
    """
    b = _cluster_bins(particles, cell_m, yaw_bins)
    ixy = b[:, :2] - (b[:, :2].min(dim=0).values - 1)  # >= 1, so a neighbour's y never wraps into the next x
    ny = int(ixy[:, 1].max()) + 2

    def key(x: Tensor, y: Tensor, a: Tensor) -> Tensor:  # increases with (x, y, a) lexicographically
        return (x * ny + y) * yaw_bins + a

    bins, inverse = torch.unique(key(ixy[:, 0], ixy[:, 1], b[:, 2]), return_inverse=True)  # sorted [K]
    mass = torch.zeros(bins.shape[0], dtype=torch.float64).index_add_(0, inverse, weights.double())
    bx, by, ba = bins // (ny * yaw_bins), (bins // yaw_bins) % ny, bins % yaw_bins
    d = _BLOCK_OFFSETS.unsqueeze(-1)  # [27, 3, 1]
    neighbour = key(bx + d[:, 0], by + d[:, 1], (ba + d[:, 2]) % yaw_bins)  # [27, K]
    at = torch.searchsorted(bins, neighbour.reshape(-1)).clamp_max(bins.shape[0] - 1).reshape(neighbour.shape)
    terms = torch.where(bins[at] == neighbour, mass[at], torch.zeros_like(mass[at]))  # [27, K]
    block = torch.cumsum(terms, dim=0)[-1]  # summed in offset order, as the reference does
    best = int(torch.argmax(block))
    cx, cy, ca = int(bx[best]), int(by[best]), int(ba[best])
    dyaw = (b[:, 2] - ca) % yaw_bins
    return ((ixy[:, 0] - cx).abs() <= 1) & ((ixy[:, 1] - cy).abs() <= 1) & (torch.minimum(dyaw, yaw_bins - dyaw) <= 1)


def heaviest_cluster_reference(particles: Tensor, weights: Tensor, cell_m: float, yaw_bins: int) -> Tensor:
    """Plain loop reference of :func:`heaviest_cluster` (a dictionary of bins; each occupied bin's block summed)."""
    bins = [tuple(int(v) for v in row) for row in _cluster_bins(particles, cell_m, yaw_bins)]
    w = weights.double().tolist()
    per_bin: dict[tuple[int, int, int], float] = {}
    for key, wi in zip(bins, w, strict=True):
        per_bin[key] = per_bin.get(key, 0.0) + wi

    def block(centre: tuple[int, int, int]) -> list[tuple[int, int, int]]:
        x, y, a = centre
        return [(x + dx, y + dy, (a + da) % yaw_bins) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for da in (-1, 0, 1)]

    best, best_mass = None, -1.0
    for c in sorted(per_bin):
        m = 0.0
        for k in block(c):
            m += per_bin.get(k, 0.0)
        if m > best_mass:
            best, best_mass = c, m
    members = set(block(best))
    return torch.tensor([key in members for key in bins], dtype=torch.bool)


def cluster_pose_stats(particles: Tensor, weights: Tensor, cell_m: float, yaw_bins: int
                       ) -> tuple[np.ndarray, np.ndarray, float]:
    """Eq. 9 over the heaviest cluster -> (pose (x, y, alpha) [3], covariance [3, 3], cluster mass).

    The pose is the weighted mean of the cluster's particles (circular mean yaw).  The covariance is that of
    *all* particles about this pose, ``sum w d d^T`` with the yaw deviations wrapped, so mass left in other
    modes still shows as uncertainty (and keeps ``converged`` false while the filter is multimodal).
    """
    w = weights.double()
    mask = heaviest_cluster(particles, w, cell_m, yaw_bins)
    mass = float(w[mask].sum())
    pose, _ = weighted_pose_stats(particles[mask], w[mask] / mass)
    p = particles.double()
    d = torch.stack([p[:, 0] - pose[0], p[:, 1] - pose[1], wrap_angle(p[:, 2] - pose[2])], dim=1)
    cov = ((d * w.unsqueeze(1)).T @ d).numpy()
    return pose, cov, mass


class ParticleFilter:
    """Monte Carlo localisation on pose heatmaps; one instance per tracked robot.

    Use: ``initialise(heatmap)`` (or a first ``update``), then per frame ``predict(delta)`` and
    ``update(heatmap)``, and read ``estimate()``.
    """

    def __init__(self, cfg: ParticleFilterConfig, seed: int):
        self.cfg = cfg
        self.seed = int(seed)
        self.recovery = True
        """Kidnapped-robot injection on (the default); :meth:`reset` leaves it as it is."""
        self.reset()

    def reset(self) -> None:
        """Forget all particles and the running means; the random stream restarts from the seed."""
        self.generator = torch.Generator().manual_seed(self.seed)
        self.particles = torch.zeros(0, 3, dtype=torch.float64)  # [N, 3] (x, y, alpha)
        self.log_weights = torch.zeros(0, dtype=torch.float64)  # [N] normalised log w
        self.w_slow = 0.0
        self.w_fast = 0.0
        self.last_injected = 0
        self.last_resampled = False

    @property
    def initialised(self) -> bool:
        return self.particles.shape[0] > 0

    @property
    def weights(self) -> Tensor:
        """Normalised weights [N] float64."""
        return torch.exp(self.log_weights)

    @property
    def n_eff(self) -> float:
        """Effective sample size 1 / sum w^2."""
        return effective_sample_size(self.weights)

    def initialise(self, heatmap: Heatmap) -> None:
        """Draw ``cfg.particles`` particles from ``heatmap`` with equal weights."""
        n = self.cfg.particles
        self.particles = heatmap.sample(n, self.generator)
        self.log_weights = torch.full((n,), -math.log(n), dtype=torch.float64)
        self.w_slow = 0.0
        self.w_fast = 0.0

    def initialise_at(self, xya: np.ndarray, std_xy: float, std_yaw: float) -> None:
        """Start the particles around a known pose (x, y, alpha) with Gaussian spreads (m, rad)."""
        n = self.cfg.particles
        centre = torch.as_tensor(np.asarray(xya, dtype=np.float64))
        if centre.shape != (3,) or not torch.isfinite(centre).all():
            raise ValueError(f"ParticleFilter.initialise_at: pose must be finite (x, y, alpha), got {xya!r}")
        noise = torch.randn(n, 3, generator=self.generator, dtype=torch.float64) * \
            torch.tensor([std_xy, std_xy, std_yaw], dtype=torch.float64)
        p = centre + noise
        p[:, 2] = wrap_angle(p[:, 2])
        self.particles = p
        self.log_weights = torch.full((n,), -math.log(n), dtype=torch.float64)
        self.w_slow = 0.0
        self.w_fast = 0.0

    def predict(self, delta: np.ndarray | None) -> None:
        """Move the particles by the body-frame odometry ``delta`` (dx, dy, dalpha) [3] plus motion noise.

        A None delta or an uninitialised filter leaves the particles as they are; a non-finite delta is a ValueError.
        """
        d = check_odometry(delta)
        if d is None or not self.initialised:
            return
        n = self.particles.shape[0]
        std = torch.tensor([self.cfg.motion_noise_xy, self.cfg.motion_noise_xy,
                            math.radians(self.cfg.motion_noise_yaw_deg)], dtype=torch.float64)
        noisy = torch.from_numpy(d) + torch.randn(n, 3, generator=self.generator, dtype=torch.float64) * std
        self.particles = torch.from_numpy(apply_delta(self.particles.numpy(), noisy.numpy()))  # NumPy: 1 000
        # particles are too few for torch's per-operation overhead

    def update(self, heatmap: Heatmap, extra_log_likelihood: Callable[[Tensor], Tensor] | None = None) -> None:
        """Weigh the particles by ``heatmap`` (plus ``extra_log_likelihood(particles [N, 3]) -> [N]`` when given,
        another sensor's term); inject and resample as needed.  Initialises an empty filter."""
        if not self.initialised:
            self.initialise(heatmap)
            return
        cfg = self.cfg
        n = self.particles.shape[0]
        log_lik = cfg.temperature * heatmap.lookup(self.particles, cfg.log_floor)  # [N]
        if extra_log_likelihood is not None:
            extra = torch.as_tensor(extra_log_likelihood(self.particles), dtype=torch.float64)
            if extra.shape != log_lik.shape or not torch.isfinite(extra).all():
                raise ValueError(f"extra_log_likelihood must give {n} finite values, got {tuple(extra.shape)}")
            log_lik = log_lik + extra
        joint = self.log_weights + log_lik
        log_total = torch.logsumexp(joint, dim=0)  # log sum_i w_i p_i: the average likelihood under the prior
        self.log_weights = joint - log_total
        w_avg = math.exp(float(log_total))
        self.w_slow = w_avg if self.w_slow == 0.0 else self.w_slow + cfg.alpha_slow * (w_avg - self.w_slow)
        self.w_fast = w_avg if self.w_fast == 0.0 else self.w_fast + cfg.alpha_fast * (w_avg - self.w_fast)
        p_inject = max(0.0, 1.0 - self.w_fast / self.w_slow) if self.w_slow > 0 and self.recovery else 0.0
        inject = torch.rand(n, generator=self.generator, dtype=torch.float64) < p_inject if p_inject > 0 else None
        k = int(inject.sum()) if inject is not None else 0
        self.last_injected = k
        weights = self.weights
        self.last_resampled = k > 0 or effective_sample_size(weights) < cfg.resample_ratio * n
        if self.last_resampled:
            u0 = float(torch.rand((), generator=self.generator, dtype=torch.float64))
            self.particles = self.particles[systematic_resample(weights, u0)]
            self.log_weights = torch.full((n,), -math.log(n), dtype=torch.float64)
        if k > 0:  # AMCL injects during resampling; drawn from the current heatmap ("sensor resetting")
            self.particles[inject] = heatmap.sample(k, self.generator)

    def estimate(self, read_out: str | None = None) -> Estimate:
        """Eq. 9: weighted mean (x, y), circular-mean yaw, covariance; converged: sqrt(var x + var y) < converged_m.

        ``read_out`` (default ``cfg.estimate``): ``"mean"`` over all particles, or ``"cluster"``, the heaviest
        cluster's pose (:func:`cluster_pose_stats`).  Reading the filter out does not change it."""
        if not self.initialised:
            raise RuntimeError("ParticleFilter.estimate: the filter has no particles (call initialise or update first)")
        read_out = self.cfg.estimate if read_out is None else read_out
        if read_out not in ("mean", "cluster"):
            raise ValueError(f"ParticleFilter.estimate: read_out must be 'mean' or 'cluster', got {read_out!r}")
        if read_out == "cluster":
            mean, cov, _ = cluster_pose_stats(self.particles, self.weights, self.cfg.cluster_cell_m,
                                              self.cfg.cluster_yaw_bins)
        else:
            mean, cov = weighted_pose_stats(self.particles, self.weights)
        spread = math.sqrt(max(cov[0, 0] + cov[1, 1], 0.0))
        return Estimate(x=float(mean[0]), y=float(mean[1]), yaw=float(mean[2]), covariance=cov,
                        converged=spread < self.cfg.converged_m)
