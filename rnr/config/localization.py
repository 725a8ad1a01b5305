"""The localizers: the correlation localizer's architecture, the particle filter, and the two baselines."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rnr.config.fields import param


@dataclass
class LocalizerConfig:
    """Correlation localizer's architecture (Section IV-B): query maps, rotations (eq. 8), F_k / F_q / F_E.
    A trained net records these and refuses to load under others."""

    window: int = param(32, "query map side in cells (32 x 0.25 m = 8 m), camera at the centre cell heading +x", ge=4)
    rotations: int = param(36, "R query rotations over 360 degrees", ge=4)
    feature_dim: int = param(16, "channels of the F_k / F_q feature maps that are correlated", ge=1)
    unet_width: int = param(32, "channels of the first F_k / F_q U-Net level (doubled per level)", ge=4)
    unet_levels: int = param(2, "down-sampling levels of the F_k / F_q U-Nets", ge=1, le=4)
    head_width: int = param(16, "channels of the F_E head over the R x U x V correlation volume", ge=1)
    proposed_rotation: Literal["weighted", "plain"] = param("weighted", "query rotation of the proposed localizer: weighted = eq. 8 (RNR-Map++), plain = the original RNR-Map's (an ablation; rnr_map is always plain)")
    rotate_features: bool = param(True, "run F_q once and rotate its features (same plain / weighted rule) instead of running F_q on R rotated query maps")


@dataclass
class ParticleFilterConfig:
    """Heatmap-weighted particle filter (eq. 9)."""

    particles: int = param(1000, "number of particles", ge=1)
    motion_noise_xy: float = param(0.05, "std of the translation noise added per step in the body frame, metres", ge=0)
    motion_noise_yaw_deg: float = param(3.0, "std of the yaw noise added per step, degrees", ge=0)
    temperature: float = param(1.0, "tau: log w += tau * log H(u, v, alpha)", gt=0)
    resample_ratio: float = param(0.5, "systematic resampling when N_eff < resample_ratio * N", gt=0, le=1)
    alpha_slow: float = param(0.001, "rate of the slow running mean of the likelihood (AMCL)", gt=0, lt=1)
    alpha_fast: float = param(0.1, "rate of the fast running mean of the likelihood (AMCL)", gt=0, lt=1)
    log_floor: float = param(-20.0, "log-likelihood of particles off the map or on unobserved cells", lt=0)
    converged_m: float = param(0.5, "the filter is converged when the particles' positional spread is below this", gt=0)
    estimate: Literal["mean", "cluster"] = param("mean", "read-out: mean = eq. 9 over all particles (the paper); cluster = eq. 9 over the heaviest cluster (AMCL's pose), robust while the particles are multimodal")
    cluster_cell_m: float = param(0.25, "cluster read-out: position bin size, metres (the heaviest 3x3x3 block of bins is the cluster)", gt=0)
    cluster_yaw_bins: int = param(12, "cluster read-out: yaw bins over 360 degrees", ge=3)


@dataclass
class LocNerfConfig:
    """Loc-NeRF reimplementation (baseline, Table II)."""

    max_particles: int = param(500, "initial particles, in proportion to the free area, at most this many (paper: 500)", ge=1)
    particles_per_m2: float = param(20.0, "initial particles per square metre of free space", gt=0)
    min_particles: int = param(100, "particle count after the one-way cut when the spread first falls below a threshold", ge=1)
    batch_pixels: int = param(64, "random pixels rendered per particle per step, from the downsampled image", ge=1)
    downsample: int = param(4, "image down-sampling before the pixels are drawn", ge=1)
    power: float = param(4.0, "weights are MSE^-power", gt=0)
    anneal_halve_m: float = param(0.08, "when the particles' spread falls below this (m), the motion noise halves", gt=0)
    anneal_quarter_m: float = param(0.03, "below this spread (m) the motion noise is a quarter", gt=0)
    motion_noise_xy: float = param(0.02, "std of the translation noise per step, metres", ge=0)
    motion_noise_yaw_deg: float = param(2.0, "std of the yaw noise per step, degrees", ge=0)
    jitter_particles: int = param(12, "convergence protection: this many particles are jittered each step", ge=0)
    jitter_m: float = param(0.2, "uniform jitter of those particles' positions, metres", ge=0)
    init_xy_m: float = param(0.5, "with a known start pose, particles start uniformly within +- this (m) of it", ge=0)
    init_yaw_deg: float = param(20.0, "with a known start pose, particles start within +- this yaw (degrees)", ge=0)


@dataclass
class OptimConfig:
    """RNR-Map's optimisation-based tracking (baseline, Tables II-III)."""

    iterations: int = param(10, "Adam iterations per frame", ge=1)
    lr: float = param(0.02, "Adam learning rate on (x, y, alpha)", gt=0, le=10)
    rays: int = param(200, "random rays rendered per iteration", ge=1)
    depth_weight: float = param(0.1, "L1 colour + depth_weight * L1 depth", ge=0)
