"""Strict, typed configuration of the pipeline (one dataclass per ``params.yaml`` section).

Every field carries a one-line doc (``param(..., doc=...)``) and optional range checks.
Loading is strict: an unknown key, a wrong type or an out-of-range value is a
:class:`ConfigError` that names the dotted key.  Overlays (``configs/smoke.yaml``,
``configs/paper.yaml``) are *partial* YAML files deep-merged into ``params.yaml`` by::

    python -m rnr.config apply configs/smoke.yaml          # rewrites params.yaml in place
    python -m rnr.config check                              # validates params.yaml
    python -m rnr.config show                               # every key with its doc

so that DVC hashes the parameters the stages really read.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import io
import math
import sys
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

PARAMS_FILE = Path("params.yaml")


class ConfigError(ValueError):
    """A parameter file is invalid; the message names the file and the dotted key."""


def param(default: Any, doc: str, *, ge: float | None = None, gt: float | None = None,
          le: float | None = None, lt: float | None = None) -> Any:
    """A dataclass field with a one-line ``doc`` and optional numeric bounds."""
    meta = {"doc": doc, "ge": ge, "gt": gt, "le": le, "lt": lt}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    if dataclasses.is_dataclass(default):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return field(default=default, metadata=meta)


def section(cls: type, doc: str) -> Any:
    """A nested section field whose default is ``cls()``."""
    return field(default_factory=cls, metadata={"doc": doc})


# --------------------------------------------------------------------------- sections


@dataclass
class SplitConfig:
    """Where the scenes of one split (train or test) come from."""

    source: Literal["synthetic", "scannet"] = param("synthetic", "synthetic (embedded, generated) or scannet (a ScanNet copy)")
    root: str = param("", "ScanNet root holding <scene>/<scene>.sens or <scene>/{color,depth,pose,intrinsic}; unused for synthetic")
    scenes: int | list[str] = param(2, "a scene count (synthetic: generated; scannet: drawn with the seed from split_list), or explicit ScanNet scene names")
    split_list: Literal["train", "val", "test"] = param("train", "official ScanNet split list a scene count is drawn from")
    up: Literal["z", "auto"] = param("z", "world up axis: z (already z-up, as ScanNet) or auto (estimate gravity from depth and trajectory)")
    max_frames: int = param(0, "keep at most this many frames per scene, evenly strided (0 = all)", ge=0)


@dataclass
class DataConfig:
    """Scene selection for the training and test splits."""

    train: SplitConfig = section(lambda: SplitConfig(scenes=24, split_list="train"), "training scenes")
    test: SplitConfig = section(lambda: SplitConfig(scenes=6, split_list="test"), "test scenes")
    skip_bad_frames: bool = param(False, "count and skip frames whose files are missing or corrupt instead of stopping with an error")


@dataclass
class SyntheticConfig:
    """The embedded procedural indoor scenes (written in ScanNet's export layout)."""

    frames_per_scene: int = param(200, "frames rendered along each scene's camera trajectory", ge=2)
    width: int = param(640, "image width in pixels (colour and depth share the camera)", ge=16)
    height: int = param(480, "image height in pixels", ge=16)
    fx: float = param(577.591, "focal length in pixels (ScanNet-like depth intrinsics)", gt=0)
    fy: float = param(577.591, "focal length in pixels", gt=0)
    cx: float = param(318.905, "principal point x in pixels", ge=0)
    cy: float = param(242.684, "principal point y in pixels", ge=0)
    min_rooms: int = param(1, "fewest rooms per scene", ge=1, le=6)
    max_rooms: int = param(3, "most rooms per scene", ge=1, le=6)
    step_m: float = param(0.12, "camera travel between consecutive frames in metres", gt=0)
    camera_height_min: float = param(1.0, "lowest camera height above the floor in metres", gt=0)
    camera_height_max: float = param(1.7, "highest camera height above the floor in metres", gt=0)
    robot_camera_share: float = param(0.0, "share of the synthetic training scenes recorded from a robot-mounted camera instead (height robot_camera_height_min..max): the last round(share x scenes) of the train split; test scenes stay hand-held like ScanNet's", ge=0, le=1)
    robot_camera_height_min: float = param(0.35, "lowest robot-mounted camera height above the floor in metres (a Jackal's Kinect: 0.45)", gt=0)
    robot_camera_height_max: float = param(0.55, "highest robot-mounted camera height above the floor in metres", gt=0)
    tilt_jitter_deg: float = param(4.0, "standard deviation of roll and pitch jitter in degrees", ge=0)
    max_depth_m: float = param(6.0, "sensor range: depth beyond it reads 0 (invalid)", gt=0)
    depth_noise: float = param(0.0019, "depth noise std is depth_noise * z^2 (metres), Kinect-like", ge=0)
    edge_hole_prob: float = param(0.5, "probability that a pixel on a depth discontinuity reads 0", ge=0, le=1)
    invalid_pose_fraction: float = param(0.01, "fraction of frames written with a -inf pose, as real ScanNet has", ge=0, lt=1)
    jpeg_quality: int = param(90, "JPEG quality of the colour images", ge=1, le=100)
    workers: int = param(2, "processes generating scenes in parallel", ge=1)


@dataclass
class ResizeConfig:
    """Resizing to a common focal length and alignment to a z-up, floor-at-0 world."""

    focal: float = param(128.0, "target focal length fx = fy in pixels (the paper's 128)", gt=0)
    crop_px: int = param(2, "pixels cropped from every border after resizing (invalid borders)", ge=0)
    max_depth_m: float = param(10.0, "depth beyond this range is set invalid (0)", gt=0)
    map_fraction: float = param(0.1, "fraction of frames, uniformly sampled, used later to build maps", gt=0, le=1)
    gravity_frames: int = param(60, "frames used to estimate gravity and the floor height", ge=1)
    floor_range_m: float = param(3.0, "only depth nearer than this is used to find the floor (far depth bends)", gt=0)
    workers: int = param(2, "processes resizing scenes in parallel", ge=1)


@dataclass
class MapConfig:
    """The RNR-Map grid (eq. 1) and which back-projected points are registered."""

    size: int = param(128, "cells per side, U = V (the paper's 128)", ge=8)
    cell_size: float = param(0.25, "cell side s in metres (the paper's 0.25 m)", gt=0)
    height_min: float = param(-0.1, "lowest registered point height above the floor, metres", ge=-5)
    height_max: float = param(2.8, "highest registered point height above the floor, metres", le=10)
    max_depth_m: float = param(6.0, "depth beyond this is not registered, metres", gt=0)


@dataclass
class EncoderConfig:
    """The RNR-Map++ encoder: RGB-D (+ positional encoding) to latents C_t and weight logits B_t."""

    latent_dim: int = param(32, "latent size D per pixel and per map cell", ge=1)
    width: int = param(64, "channels of the convolutional layers", ge=4)
    pe_bands: int = param(6, "frequency bands L of the positional encoding gamma(q) (eq. 5)", ge=1, le=16)
    logit_bound: float = param(5.0, "weight logits are bound * tanh(raw / bound): beta ratios stay within exp(2 bound)", gt=0)
    center_logits: bool = param(False, "subtract each image's mean raw logit before the bound: softmax ignores the "
                                       "common mode, which otherwise drifts into the tanh bound and leaves beta uniform")
    pe_init: Literal["shared", "zero"] = param("shared", "initial stem weights of the positional-encoding channels: shared = "
                                               "PyTorch's default over all input channels (the 6 L PE channels then "
                                               "shrink the RGB-D weights' initial scale by sqrt(in channels / 4)); zero = "
                                               "RGB-D weights as in the encoder without PE, PE weights 0 (README: \"What the encoder's PE does here\")")


@dataclass
class RendererConfig:
    """The map-conditioned radiance field and its volume renderer (GSN-style)."""

    layers: int = param(4, "MLP layers (GSN: 8)", ge=1)
    width: int = param(64, "MLP width (GSN: 128)", ge=8)
    pe_bands: int = param(6, "frequency bands of the in-cell position and height encoding (GSN: 10)", ge=1, le=16)
    samples: int = param(24, "samples per ray (GSN: 64)", ge=2)
    near: float = param(0.1, "nearest sample along a ray, metres", ge=0)
    far: float = param(6.0, "farthest sample along a ray, metres", gt=0)
    latent_rms: float = param(1.0, "map latents are rescaled to this RMS per dimension before the FiLM layers "
                                   "(the encoder's unit-norm latents have 1/sqrt(D))", gt=0)


@dataclass
class ModelConfig:
    """Map grid, encoder and renderer of RNR-Map++ (shared by all Weight x PE variants)."""

    map: MapConfig = section(MapConfig, "map grid and registration filter")
    encoder: EncoderConfig = section(EncoderConfig, "encoder")
    renderer: RendererConfig = section(RendererConfig, "renderer")


@dataclass
class TrainAutoencoderConfig:
    """Autoencoder training of encoder + renderer on clips of the training scenes."""

    steps: int = param(600, "optimisation steps per Weight x PE variant", ge=1)
    lr: float = param(1e-3, "Adam learning rate (the peak of the schedule)", gt=0)
    warmup_steps: int = param(0, "linear learning-rate warm-up over the first steps (0 = none)", ge=0)
    lr_final_ratio: float = param(1.0, "the learning rate decays by a half cosine to this fraction of lr at the last "
                                       "step (1 = constant, the default; README: Table I against training length)",
                                  ge=0, le=1)
    clip_frames: int = param(8, "frames per clip (context frames build the map, the rest are unseen targets)", ge=2)
    clip_stride: int = param(3, "frames skipped between consecutive clip frames", ge=1)
    context_every: int = param(2, "every n-th clip frame is a context frame (seen by the map)", ge=1)
    rays: int = param(1024, "rays rendered per step, half from seen and half from unseen frames", ge=16)
    depth_weight: float = param(1.0, "weight of the L1 depth loss, depth in metres (0.1, the original tracking's "
                                     "L1(depth)/10, left the 600-step model's geometry unlearned)", ge=0)
    grad_clip: float = param(1.0, "clip the gradient norm to this before each Adam step (0 = off)", ge=0)
    logit_lr_scale: float = param(1.0, "learning rate of the weight-logit head as a multiple of lr (Adam moves every "
                                       "parameter by about lr a step, however small its gradient)", gt=0)
    logit_l2: float = param(0.0, "weight of an L2 penalty on the weight logits (mean over the registered pixels): "
                                 "a restoring force against the head's random walk into the tanh bound (README: weight head)", ge=0)
    height_decorrelation: float = param(0.0, "weight of a penalty on the share of the latents' variance within map "
                                             "cells that the pixels' heights alone explain (rnr.mapping.height_share; "
                                             "README: What the encoder's PE does here)", ge=0)
    colour_retention: float = param(0.1, "weight of a penalty 1 - R^2 of a linear read-out of the context pixels' colour "
                                         "from their latents (rnr.mapping.colour_probe, a ridge fit; README: colour "
                                         "retention)", ge=0)
    checkpoint_every: int = param(100, "steps between checkpoints (a killed run resumes from the last one)", ge=1)
    clips_per_step: int = param(1, "clips per step (each rays rays); torchrun processes share them, the result does not depend on their number", ge=1)


@dataclass
class EvalReconConfig:
    """Rendering evaluation of the test maps (Table I)."""

    full_stride: int = param(10, "render every n-th frame for the Full set (1 = all frames)", ge=1)
    max_seen: int = param(0, "at most this many Seen frames per scene (0 = all)", ge=0)
    lpips: bool = param(True, "compute LPIPS when the lpips package and its weights load offline")


@dataclass
class LocalizationConfig:
    """Correlation localizer (Section IV-B): query maps, rotations (eq. 8), F_k / F_q / F_E and its training."""

    window: int = param(32, "query map side in cells (32 x 0.25 m = 8 m), camera at the centre cell heading +x", ge=4)
    rotations: int = param(36, "R query rotations over 360 degrees", ge=4)
    feature_dim: int = param(16, "channels of the F_k / F_q feature maps that are correlated", ge=1)
    unet_width: int = param(32, "channels of the first F_k / F_q U-Net level (doubled per level)", ge=4)
    unet_levels: int = param(2, "down-sampling levels of the F_k / F_q U-Nets", ge=1, le=4)
    head_width: int = param(16, "channels of the F_E head over the R x U x V correlation volume", ge=1)
    proposed_rotation: Literal["weighted", "plain"] = param("weighted", "query rotation of the proposed localizer: weighted = eq. 8 (RNR-Map++), plain = the original RNR-Map's (an ablation; rnr_map is always plain)")
    rotate_features: bool = param(True, "run F_q once and rotate its features (same plain / weighted rule) instead of running F_q on R rotated query maps")
    steps: int = param(3000, "training steps of each localizer (1500 until 2026-12-21: README, Localizer training)", ge=1)
    lr: float = param(1e-3, "Adam learning rate (the peak of the schedule)", gt=0)
    warmup_steps: int = param(50, "linear learning-rate warm-up over the first steps (at most a quarter of them)", ge=0)
    lr_final_ratio: float = param(0.05, "the learning rate decays by a half cosine to this fraction of lr at the last step (1 = constant)", ge=0, le=1)
    grad_clip: float = param(1.0, "clip the gradient's global norm to this (0 = no clipping)", ge=0)
    batch: int = param(8, "queries per training step", ge=1)
    target_sigma_cells: float = param(1.0, "std of the Gaussian target around the true (u, v) cell, in cells (0 = one-hot)", ge=0)
    origin_shift_cells: int = param(8, "key maps' origins are shifted by up to this many cells in training", ge=0)
    key_rotations: int = param(4, "training key maps per scene: the scene as recorded and its map frames registered again in the world turned about the vertical by k * 360 / K degrees, 0 < k < K (1 = as recorded only)", ge=1)
    checkpoint_every: int = param(100, "steps between checkpoints (a killed run resumes from the last one)", ge=1)
    validate_every: int = param(250, "steps between held-out top-1 evaluations in training (0 = only at the end)", ge=0)
    query_pool: int = param(96, "training frames per scene whose query maps are precomputed (0 = all frames)", ge=0)
    eval_queries: int = param(4, "held-out frames per training scene for the stage's top-1 accuracy", ge=0)
    odometry_noise_xy: float = param(0.02, "std of the noise added to relative ground-truth translations in evaluation, metres per frame", ge=0)
    odometry_noise_yaw_deg: float = param(1.0, "std of the noise added to relative ground-truth yaw in evaluation, degrees per frame", ge=0)
    max_frames: int = param(0, "evaluate at most this many Full frames per test scene (0 = all)", ge=0)
    frame_stride: int = param(5, "every n-th frame of a test scene is one step of its evaluation sequence (1 = every frame)", ge=1)
    baseline_max_frames: int = param(20, "the rendering baselines (Loc-NeRF, optimisation) run on at most this many frames per scene (0 = all)", ge=0)
    success_m: float = param(0.5, "a frame counts towards RR when its distance error is below this (paper: 0.5 m)", gt=0)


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
    lr: float = param(0.02, "Adam learning rate on (x, y, alpha)", gt=0)
    rays: int = param(200, "random rays rendered per iteration", ge=1)
    depth_weight: float = param(0.1, "L1 colour + depth_weight * L1 depth", ge=0)


@dataclass
class NavigationConfig:
    """RNR-Nav in simulation (Section IV-C, Table III)."""

    robot_length: float = param(0.51, "Jackal footprint length, metres", gt=0)
    robot_width: float = param(0.43, "Jackal footprint width, metres", gt=0)
    robot_height: float = param(0.6, "sim: the Jackal with its Kinect mount is this tall; obstacles whose underside is higher (table tops) do not collide, metres (keep obstacle_max_height at or above it)", gt=0)
    safety_margin: float = param(0.1, "obstacles are inflated by the robot radius plus this, metres", ge=0)
    occupancy_resolution: float = param(0.05, "occupancy grid cell, metres", gt=0)
    forward_m: float = param(0.25, "the forward action's travel, metres", gt=0)
    turn_deg: float = param(10.0, "the turn actions' angle, degrees", gt=0)
    actuation_noise_xy: float = param(0.02, "std of the actuation noise of a forward step, metres", ge=0)
    actuation_noise_yaw_deg: float = param(1.0, "std of the actuation noise of a step's heading, degrees", ge=0)
    odometry_drift: float = param(0.02, "wheel odometry: relative std of the reported travel and turn", ge=0)
    local_goal_m: float = param(1.0, "local goal this far along the planned path, metres", gt=0)
    replan_jump_m: float = param(0.5, "replan when the pose estimate jumps by more than this, metres", gt=0)
    stop_m: float = param(0.30, "stop when the estimated distance to the target is below this, metres", gt=0)
    stop_requires_converged: bool = param(True, "STOP only on a converged estimate (Estimate.converged); near the target with an unconverged one the robot turns in place, for at most a full turn, until it settles")
    success_m: float = param(0.5, "an episode succeeds when the robot stops within this of the goal, metres", gt=0)
    max_steps: int = param(186, "actions per episode before it counts as a failure (the look-around included)", ge=1)
    look_around_steps: int = param(36, "global localization: the robot first turns in place (LEFT) this many steps, a full turn at 10 degrees, so the filter sees all round before it plans (0 = drive at once)", ge=0)
    camera_height: float = param(0.45, "Kinect mount height above the floor, metres", gt=0)
    camera_pitch_deg: float = param(0.0, "Kinect mount pitch, degrees (up positive)")
    mapping_frames: int = param(300, "frames of the recorded mapping drive of each environment", ge=10)
    kinect_width: int = param(640, "sim Kinect v1 image width, pixels", ge=16)
    kinect_height: int = param(480, "sim Kinect v1 image height, pixels", ge=16)
    kinect_fx: float = param(525.0, "sim Kinect v1 focal length fx, pixels", gt=0)
    kinect_fy: float = param(525.0, "sim Kinect v1 focal length fy, pixels", gt=0)
    kinect_cx: float = param(319.5, "sim Kinect v1 principal point x, pixels", ge=0)
    kinect_cy: float = param(239.5, "sim Kinect v1 principal point y, pixels", ge=0)
    depth_min_m: float = param(0.5, "sim Kinect: depth nearer than this reads 0 (invalid), metres", ge=0)
    depth_max_m: float = param(5.0, "sim Kinect: depth beyond this reads 0 (invalid), metres", gt=0)
    depth_noise: float = param(0.0019, "sim Kinect: depth noise std is depth_noise * z^2, metres", ge=0)
    edge_hole_prob: float = param(0.5, "sim Kinect: probability that a pixel on a depth discontinuity reads 0", ge=0, le=1)
    record_focal: float = param(128.0, "focal length of the images in the recorded bags (128: at the map focal, 156x117; 525: full VGA)", gt=0)
    mapping_rate_hz: float = param(10.0, "frame rate of the recorded mapping drive (message stamps)", gt=0)
    mapping_grid_m: float = param(2.0, "mapping drive: spacing of the viewpoints it visits (it turns a full circle at each), metres", gt=0)
    obstacle_min_height: float = param(0.05, "occupancy: points higher than this above the floor are obstacles, metres", gt=0)
    obstacle_max_height: float = param(0.6, "occupancy: ... up to this height (the Jackal with its Kinect mount), metres", gt=0)
    floor_max_height: float = param(0.03, "occupancy: points within this of the floor mark their cell free, metres", gt=0)
    occupancy_max_depth_m: float = param(3.0, "occupancy: only depth nearer than this is used (Kinect noise grows as z^2), metres", gt=0)
    obstacle_min_points: int = param(2, "occupancy: a cell is an obstacle when at least this many points fall in the height band", ge=1)
    inflate_unknown: bool = param(True, "safe region: unknown cells are inflated like obstacles (conservative); false: only unknown cells themselves are unsafe")
    unknown_hole_max_m2: float = param(0.01, "safe region: an unknown pocket up to this area whose every neighbour cell is free (a hole in the seen floor: depth dropouts, sparse coverage) counts as free; pockets touching an obstacle or the grid's edge stay unknown; 0 = none, m^2", ge=0)
    snap_m: float = param(0.5, "planner: start and goal snap to the nearest safe cell within this; farther means no path, metres", ge=0)
    clearance_cost_m: float = param(0.25, "planner: cells closer than this beyond the safe radius cost up to 3x, keeping paths off the margin's edge, metres", ge=0)
    goal_min_confidence: float = param(0.005, "set_goal raises GoalNotFound when locate_goal's confidence (heatmap mass within 0.5 m and one yaw bin of its peak) is below this; a flat heatmap over ~400 cells gives ~0.002, the default run's goal images 0.007-0.08", ge=0)
    goal_candidates: int = param(64, "rnr_nav_check: heatmap modes (non-maximum suppressed) checked against the occupancy map for the goal pose", ge=1)
    goal_scan_points: int = param(400, "rnr_nav_check: at most this many obstacle-band and this many floor points of the goal depth", ge=1)
    goal_scan_sigma_m: float = param(0.1, "rnr_nav_check: likelihood field std of an obstacle point's distance to the nearest occupied cell, metres", gt=0)
    goal_scan_kappa: float = param(20.0, "rnr_nav_check: the scan log-likelihood is divided by this (neighbouring pixels are not independent)", gt=0)
    goal_yaw_sweep: bool = param(True, "rnr_nav_check: each candidate's cell is also tried at every heatmap yaw bin, and the one its depth fits best joins the candidates (the heatmap places a goal image's cell far better than its yaw)")
    goal_search: bool = param(True, "rnr_nav_check: candidates also from an exhaustive search of the goal depth on the occupancy map (every free cell on a goal_search_stride_m grid at goal_search_yaw_bins yaws), for goal images whose heatmap misses the place (little valid depth: Laboratory plant_pillar)")
    goal_search_stride_m: float = param(0.25, "rnr_nav_check search: grid spacing of the searched cells, metres (candidates then refine within goal_refine_m)", gt=0)
    goal_search_yaw_bins: int = param(36, "rnr_nav_check search: yaws tried per cell", ge=1)
    goal_search_modes: int = param(64, "rnr_nav_check search: best poses (non-maximum suppressed within two strides and two yaw bins) added to the candidates", ge=1)
    goal_search_points: int = param(100, "rnr_nav_check search: the scan thinned to at most this many obstacle and this many floor points while searching", ge=1)
    goal_refine_m: float = param(0.25, "rnr_nav_check: each candidate is refined on a grid within this, then 0.4 x this, metres", ge=0)
    goal_refine_deg: float = param(10.0, "rnr_nav_check: ... and within this yaw, degrees", ge=0)
    goal_min_inliers: float = param(0.5, "rnr_nav_check: GoalNotFound when fewer than this share of the goal depth's points fit the occupancy map at the chosen pose", ge=0, le=1)
    goal_min_margin: float = param(1.0, "rnr_nav_check: GoalNotFound (ambiguous) when a candidate farther than goal_margin_m scores within this many nats of the chosen one (0 = never)", ge=0)
    goal_margin_m: float = param(1.0, "rnr_nav_check: candidates farther than this from the chosen goal count as another place, metres", gt=0)
    goal_photo: bool = param(True, "rnr_nav_check: the goal pose must also look like the mapping drive's keyframes from there (rnr/navigation/keyframes.py); false: geometry alone")
    goal_photo_points: int = param(400, "rnr_nav_check keyframe check: at most this many goal pixels above goal_photo_min_height", ge=1)
    goal_photo_min_height: float = param(0.1, "rnr_nav_check keyframe check: only goal points higher than this above the floor count (floors look alike), metres")
    goal_photo_tau: float = param(0.03, "rnr_nav_check keyframe check: a keyframe confirms a point whose colour differs by at most this (mean abs over RGB in [0, 1]; the simulator's colours are exact, real cameras need ~0.1)", gt=0, le=1)
    goal_photo_depth_tol_m: float = param(0.05, "rnr_nav_check keyframe check: a keyframe sees a point when its depth agrees within this x (1 + z), metres", gt=0)
    goal_photo_nats: float = param(50.0, "rnr_nav_check: the photometric share (0-1) times this is added to a candidate's log-probability + scan log-likelihood, nats", ge=0)
    goal_min_photo: float = param(0.5, "rnr_nav_check: GoalNotFound (no match) when less than this share of the goal's points is confirmed by a keyframe at the chosen pose", ge=0, le=1)
    start_check: bool = param(True, "rnr_nav_check: the first frame is located like the goal image (occupancy and keyframe check) and the filter starts around that pose; false, or when it is not found: the filter starts from its heatmap")
    start_check_every: int = param(9, "rnr_nav_check: while the start is not found (ambiguous, no match), the start check is tried again every this many look-around steps (9: every 90 degrees; 0: the first frame only)", ge=0)
    track_recovery: bool = param(False, "rnr_nav_check: once the start check has placed the filter, it still injects particles drawn from the heatmap when the likelihood drops (kidnapped-robot recovery); false: it does not, as ROS AMCL by default (recovery_alpha_* = 0); an unlocated start keeps recovery on")
    track_scan: bool = param(True, "rnr_nav_check: the particle filter also weighs each frame's depth on the occupancy map's likelihood field (false: the goal check alone)")
    track_scan_points: int = param(100, "rnr_nav_check tracking: at most this many obstacle-band and this many floor points per frame", ge=1)
    track_scan_kappa: float = param(20.0, "rnr_nav_check tracking: the frame's scan log-likelihood is divided by this", gt=0)


@dataclass
class BagsConfig:
    """ROS 2 bag topics (a real Jackal's bags are read unchanged by naming its topics here)."""

    rgb_topic: str = param("/camera/rgb/image_color", "sensor_msgs/msg/Image colour topic (rgb8 or bgr8)")
    depth_topic: str = param("/camera/depth/image_raw", "sensor_msgs/msg/Image depth topic (16UC1 mm or 32FC1 m)")
    camera_info_topic: str = param("/camera/rgb/camera_info", "sensor_msgs/msg/CameraInfo topic")
    odom_topic: str = param("/odometry/filtered", "nav_msgs/msg/Odometry topic (wheel odometry)")
    pose_topic: str = param("/orb_slam3/camera_pose", "geometry_msgs/msg/PoseStamped reference poses (ORB-SLAM3 in the paper)")
    tf_static_topic: str = param("/tf_static", "tf2_msgs/msg/TFMessage static transforms (camera mount)")
    max_sync_s: float = param(0.02, "colour, depth, odometry and pose messages within this many seconds are one frame", gt=0)
    compress: bool = param(True, "zstd-compress the MCAP chunks of written bags (rosbag2 storage compression)")


@dataclass
class InferenceConfig:
    """Precision of the trained encoders at inference: F_reg of every map, query maps, goal and start images
    (``rnr/inference/fast_encoder.py``).  Training always runs in float32."""

    dtype: Literal["float32", "bfloat16"] = param("float32", "float32 (the reported tables) or bfloat16 autocast of the encoder's convolutions (2-3x faster on CPUs with AMX and on recent GPUs; latent cosine to float32 >= 0.99)")
    channels_last: bool = param(True, "channels-last memory for the encoder (on a Zen 3 CPU in float32: the encoder 1.3x, a localization step 1.1x faster; latents within 1e-6 of the default layout, not bit-equal)")


@dataclass
class RuntimeConfig:
    """How stages run, not what they compute: no stage lists this section as a DVC param, since changing it
    changes memory and speed, never a result."""

    scene_cache: int = param(0, "training stages: resized scenes each process keeps in memory, reading the others when a step draws them (0 = the whole split read up front; for ScanNet under torchrun, e.g. 16)", ge=0)


@dataclass
class BenchConfig:
    """Benchmark stage: repeats and scaling sweeps."""

    warmup: int = param(3, "untimed runs before timing", ge=0)
    repeats: int = param(20, "timed runs per measurement (medians are reported)", ge=1)
    map_sizes: list[int] = param([64, 128, 256, 512], "map sides (cells) of the localization scaling curve")
    rotations: list[int] = param([18, 36, 72], "rotation counts of the localization scaling curve")
    particles: list[int] = param([100, 1000, 10000], "particle counts of the filter scaling curve")
    frames: list[int] = param([10, 50, 200], "frame counts of the mapping scaling curve")
    encoder_widths: list[int] = param([32, 48, 64], "encoder widths timed on one frame beside the configured one (GFLOP, GFLOP/s against a float32 matmul: rnr.bench.roofline)")
    max_seconds: float = param(4.0, "time budget of one measurement: slow calls get fewer repeats (at least min_repeats) and warm-ups (at least 1)", gt=0)
    min_repeats: int = param(3, "timed runs of a measurement even when they overrun max_seconds", ge=1)
    memory: bool = param(True, "measure each component's peak memory on one more, untimed call")
    threads: int = param(0, "torch threads while timing (0 = torch's default, one per core); recorded in bench.json", ge=0)
    gsn_renderer: bool = param(True, "also time Loc-NeRF and the optimisation baseline with the renderer at GSN's sizes (configs/paper.yaml: 8 layers x 128, 10 bands, 64 samples), and their ratios to ours (bench.*_gsn_*); skipped when model.renderer has them")


@dataclass
class Config:
    """The whole ``params.yaml``."""

    seed: int = param(0, "seed of every random choice (scene generation, scene draws, training)", ge=0)
    weight: bool = param(True, "proposed model uses the weighted map (softmax pixel weights, eq. 6)")
    pe: bool = param(True, "proposed model uses the positional encoding of pixel positions (eq. 5)")
    device: Literal["auto", "cpu", "cuda"] = param("auto", "auto: a GPU when one is present, else the CPU")
    data: DataConfig = section(DataConfig, "scene selection")
    synthetic: SyntheticConfig = section(SyntheticConfig, "embedded synthetic scenes")
    resize: ResizeConfig = section(ResizeConfig, "resize stage")
    model: ModelConfig = section(ModelConfig, "RNR-Map++ model sizes")
    train_autoencoder: TrainAutoencoderConfig = section(TrainAutoencoderConfig, "autoencoder training")
    eval_recon: EvalReconConfig = section(EvalReconConfig, "reconstruction evaluation")
    localization: LocalizationConfig = section(LocalizationConfig, "correlation localizer")
    particle_filter: ParticleFilterConfig = section(ParticleFilterConfig, "particle filter")
    loc_nerf: LocNerfConfig = section(LocNerfConfig, "Loc-NeRF baseline")
    optim: OptimConfig = section(OptimConfig, "optimisation-based tracking baseline")
    navigation: NavigationConfig = section(NavigationConfig, "RNR-Nav simulation")
    bags: BagsConfig = section(BagsConfig, "ROS 2 bag topics")
    inference: InferenceConfig = section(InferenceConfig, "inference precision of the trained encoders")
    bench: BenchConfig = section(BenchConfig, "benchmarks")
    runtime: RuntimeConfig = section(RuntimeConfig, "execution settings that do not change results")

    def __post_init__(self) -> None:
        s = self.synthetic
        if s.min_rooms > s.max_rooms:
            raise ConfigError(f"synthetic.min_rooms ({s.min_rooms}) exceeds synthetic.max_rooms ({s.max_rooms})")
        if s.camera_height_min > s.camera_height_max:
            raise ConfigError("synthetic.camera_height_min exceeds synthetic.camera_height_max")
        if s.robot_camera_height_min > s.robot_camera_height_max:
            raise ConfigError("synthetic.robot_camera_height_min exceeds synthetic.robot_camera_height_max")
        n = self.navigation
        if n.obstacle_max_height < n.robot_height:
            raise ConfigError(f"navigation.obstacle_max_height ({n.obstacle_max_height}) is below navigation.robot_height "
                              f"({n.robot_height}): the occupancy map would miss obstacles the robot hits")
        t = self.train_autoencoder
        if t.context_every >= t.clip_frames:
            raise ConfigError("train_autoencoder.context_every must be below train_autoencoder.clip_frames "
                              "(a clip needs unseen frames)")
        r = self.model.renderer
        if r.near >= r.far:
            raise ConfigError(f"model.renderer.near ({r.near}) must be below model.renderer.far ({r.far})")
        m = self.model.map
        if m.height_min >= m.height_max:
            raise ConfigError("model.map.height_min must be below model.map.height_max")
        for name in ("train", "test"):
            split: SplitConfig = getattr(self.data, name)
            if isinstance(split.scenes, int) and split.scenes < 1:
                raise ConfigError(f"data.{name}.scenes must be at least 1, got {split.scenes}")
            if isinstance(split.scenes, list):
                if split.source == "synthetic":
                    raise ConfigError(f"data.{name}.scenes: a list of names needs source: scannet; synthetic takes a count")
                if not split.scenes:
                    raise ConfigError(f"data.{name}.scenes: the list of scene names is empty")
            if split.source == "scannet" and not split.root:
                raise ConfigError(f"data.{name}.root must name a ScanNet folder when data.{name}.source is scannet")


# --------------------------------------------------------------------------- strict loading


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _convert(value: Any, tp: Any, key: str) -> Any:
    """Check ``value`` against the annotation ``tp``; return it (ints widened to float)."""
    origin = typing.get_origin(tp)
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices or isinstance(value, bool) != isinstance(choices[0], bool):
            raise ConfigError(f"{key}: {value!r} is not one of {list(choices)}")
        return value
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in typing.get_args(tp):
            try:
                return _convert(value, option, key)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError(f"{key}: {value!r} matches none of {' | '.join(_type_name(t) for t in typing.get_args(tp))}")
    if origin is list:
        if not isinstance(value, list):
            raise ConfigError(f"{key}: expected a list, got {type(value).__name__} {value!r}")
        (item_tp,) = typing.get_args(tp)
        return [_convert(v, item_tp, f"{key}[{i}]") for i, v in enumerate(value)]
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, key)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {type(value).__name__} {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {type(value).__name__} {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{key}: expected a finite number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {type(value).__name__} {value!r}")
        return value
    raise TypeError(f"unsupported annotation {tp!r} for {key}")


def _check_range(value: Any, meta: typing.Mapping[str, Any], key: str) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return
    bounds = (("ge", lambda a, b: a >= b, ">="), ("gt", lambda a, b: a > b, ">"),
              ("le", lambda a, b: a <= b, "<="), ("lt", lambda a, b: a < b, "<"))
    for name, ok, sign in bounds:
        limit = meta.get(name)
        if limit is not None and not ok(value, limit):
            raise ConfigError(f"{key}: {value!r} is out of range (must be {sign} {limit})")


def _build(cls: type, data: Any, prefix: str) -> Any:
    where = prefix or "params"
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        keys = ", ".join(f"{prefix}.{k}" if prefix else str(k) for k in unknown)
        raise ConfigError(f"unknown key(s) {keys}; known keys here: {', '.join(fields)}")
    defaults = cls()
    kwargs = {}
    for name, f in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name not in data:
            kwargs[name] = getattr(defaults, name)
            continue
        tp = hints[name]
        if dataclasses.is_dataclass(tp):
            # a partial section merges onto that section's own defaults
            base = dataclasses.asdict(getattr(defaults, name))
            kwargs[name] = _build(tp, deep_merge(base, data[name] or {}, key), key)
            continue
        value = _convert(data[name], tp, key)
        _check_range(value, f.metadata, key)
        kwargs[name] = value
    return cls(**kwargs)


def from_dict(data: dict[str, Any]) -> Config:
    """Build a :class:`Config` strictly from a (possibly partial) mapping."""
    return _build(Config, data, "")


def section_from_dict(cls: type, data: dict[str, Any], prefix: str) -> Any:
    """Build one section (``cls``, e.g. :class:`ModelConfig` at ``prefix`` ``"model"``) strictly from a
    possibly partial mapping: keys it lacks take their defaults, unknown keys are a ConfigError.  Used to
    read a configuration saved before a key existed as what that version ran: the key's default."""
    return _build(cls, data, prefix)


def to_dict(cfg: Any) -> dict[str, Any]:
    """A plain nested mapping of ``cfg`` (what ``params.yaml`` holds)."""
    return dataclasses.asdict(cfg)


def deep_merge(base: dict[str, Any], overlay: dict[str, Any], where: str = "") -> dict[str, Any]:
    """``overlay`` merged into a copy of ``base``; mappings merge, anything else replaces."""
    if not isinstance(overlay, dict):
        raise ConfigError(f"{where or 'overlay'}: expected a mapping, got {type(overlay).__name__}")
    out = copy.deepcopy(base)
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value, f"{where}.{key}" if where else str(key))
        else:
            out[key] = copy.deepcopy(value)
    return out


def _yaml():
    from ruamel.yaml import YAML

    yaml = YAML()  # round-trip: keeps the comments of params.yaml
    yaml.preserve_quotes = True
    yaml.width = 120
    return yaml


def _read_yaml(path: Path) -> Any:
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise ConfigError(f"cannot read {path}: {err.strerror}") from err
    try:
        return _yaml().load(text)
    except Exception as err:  # ruamel raises several parser error types
        raise ConfigError(f"{path} is not valid YAML: {err}") from err


def _plain(node: Any) -> Any:
    """ruamel's commented containers and scalar subclasses as plain dicts, lists, bools, ints, floats and
    strings.  ruamel's ``ScalarInt`` / ``ScalarString`` would otherwise reach checkpoint headers, where
    ``torch.load(weights_only=True)`` refuses them, and a killed run could not resume."""
    if isinstance(node, dict):
        return {str(k): _plain(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_plain(v) for v in node]
    for plain in (bool, int, float, str):  # bool before int: it is an int subclass
        if isinstance(node, plain):
            return plain(node)
    return node


def load_params(path: Path | str = PARAMS_FILE) -> Config:
    """Read and validate a params file; errors name the file and the key."""
    path = Path(path)
    data = _plain(_read_yaml(path))
    try:
        return from_dict(data or {})
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None


def _merge_into(node: Any, overlay: dict[str, Any]) -> None:
    """Merge ``overlay`` into the ruamel mapping ``node`` in place (comments survive)."""
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(node.get(key), dict):
            _merge_into(node[key], value)
        else:
            node[key] = value


def apply_overlay(overlay_path: Path | str, params_path: Path | str = PARAMS_FILE) -> Config:
    """Deep-merge a partial overlay into ``params_path`` (validated first, written atomically)."""
    overlay_path, params_path = Path(overlay_path), Path(params_path)
    overlay = _plain(_read_yaml(overlay_path))
    if not isinstance(overlay, dict):
        raise ConfigError(f"{overlay_path}: expected a mapping at the top level")
    doc = _read_yaml(params_path)
    try:
        cfg = from_dict(deep_merge(_plain(doc) or {}, overlay))
    except ConfigError as err:
        raise ConfigError(f"{overlay_path} merged into {params_path}: {err}") from None
    _merge_into(doc, overlay)
    buf = io.StringIO()
    _yaml().dump(doc, buf)
    from rnr.io.atomic import atomic_write_text

    atomic_write_text(params_path, buf.getvalue())
    return cfg


def describe(obj: Any = None, prefix: str = "") -> list[str]:
    """One line per key of ``obj`` (default: ``Config()``): dotted name, default and doc."""
    obj = Config() if obj is None else obj
    lines = []
    for f in dataclasses.fields(obj):
        key = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            lines.append(f"{key}:  # {f.metadata.get('doc', '')}")
            lines.extend(describe(value, key))
        else:
            lines.append(f"{key} = {value!r}  # {f.metadata.get('doc', '')}")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rnr.config", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_apply = sub.add_parser("apply", help="deep-merge a partial overlay into params.yaml")
    p_apply.add_argument("overlay", type=Path)
    p_apply.add_argument("--params", type=Path, default=PARAMS_FILE)
    p_check = sub.add_parser("check", help="validate a params file")
    p_check.add_argument("--params", type=Path, default=PARAMS_FILE)
    sub.add_parser("show", help="list every key with its default and doc")
    args = parser.parse_args(argv)
    try:
        if args.command == "apply":
            apply_overlay(args.overlay, args.params)
            print(f"merged {args.overlay} into {args.params}")
        elif args.command == "check":
            load_params(args.params)
            print(f"{args.params}: ok")
        else:
            print("\n".join(describe()))
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
