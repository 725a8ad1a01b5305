"""Evaluation protocols of Tables I and II (evaluation-only keys: no training stage depends on them)."""

from __future__ import annotations

from dataclasses import dataclass

from rnr.config.fields import param


@dataclass
class EvalReconConfig:
    """Rendering evaluation of the test maps (Table I)."""

    full_stride: int = param(10, "render every n-th frame for the Full set (1 = all frames)", ge=1)
    max_seen: int = param(0, "at most this many Seen frames per scene (0 = all)", ge=0)
    lpips: bool = param(True, "compute LPIPS when the lpips package and its weights load offline")


@dataclass
class EvalLocalizationConfig:
    """Table II's protocol: sequences, odometry noise, frame budgets and the RR radius (evaluation only:
    changing it re-runs ``eval_localization`` and what follows, never training)."""

    odometry_noise_xy: float = param(0.02, "std of the noise added to relative ground-truth translations in evaluation, metres per frame", ge=0)
    odometry_noise_yaw_deg: float = param(1.0, "std of the noise added to relative ground-truth yaw in evaluation, degrees per frame", ge=0)
    max_frames: int = param(0, "evaluate at most this many Full frames per test scene (0 = all)", ge=0)
    frame_stride: int = param(5, "every n-th frame of a test scene is one step of its evaluation sequence (1 = every frame)", ge=1)
    baseline_max_frames: int = param(20, "the rendering baselines (Loc-NeRF, optimisation) run on at most this many frames per scene (0 = all)", ge=0)
    success_m: float = param(0.5, "a frame counts towards RR when its distance error is below this (paper: 0.5 m)", gt=0)


@dataclass
class EvalRealConfig:
    """Tables I and II on the real scenes of ``data.real`` (evaluation only: the models are the pipeline's)."""

    full_frames: int = param(60, "Table I's Full set on a real scene: every n-th frame with n the largest stride that leaves at least this many (every frame when the scene has fewer)", ge=1)
    max_frames: int = param(0, "keep at most this many frames of each real scene, evenly strided (0 = all; a cap for quick runs)", ge=0)
