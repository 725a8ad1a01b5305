"""Training of the autoencoders and of the localizers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rnr.config.fields import param, section


@dataclass
class PhotometricConfig:
    """Photometric augmentation of the training clips (sim-to-real; all 0 = off, the paper's training).

    One camera response per clip, drawn from the clip's random stream: exposure, white balance and gamma change
    every clip frame alike, the encoder's input and the rendering targets both (a different camera saw the
    scene); blur, sensor noise and JPEG degrade only the encoder's input (the targets stay the clean frames)."""

    exposure_stops: float = param(0.0, "exposure: every channel x 2^u, u uniform in +-this many stops", ge=0, le=4)
    white_balance: float = param(0.0, "white balance: each channel x 2^u, u uniform in +-this (0.2: about +-15 %)", ge=0, le=1)
    gamma: float = param(0.0, "gamma: colour^(2^u), u uniform in +-this", ge=0, le=1)
    blur_sigma_px: float = param(0.0, "input only: Gaussian blur with sigma uniform in [0, this] pixels", ge=0, le=5)
    noise_std: float = param(0.0, "input only: Gaussian sensor noise, std uniform in [0, this] (colour in [0, 1])", ge=0, le=0.2)
    jpeg_quality_min: int = param(0, "input only: JPEG re-encoding at a quality uniform in [this, 95] (0 = off)", ge=0, le=95)

    @property
    def enabled(self) -> bool:
        """Whether any augmentation is on."""
        return any(v > 0 for v in (self.exposure_stops, self.white_balance, self.gamma, self.blur_sigma_px,
                                   self.noise_std, self.jpeg_quality_min))


@dataclass
class TrainAutoencoderConfig:
    """Autoencoder training of encoder + renderer on clips of the training scenes."""

    init: Literal["scratch", "released"] = param("scratch", "scratch: train the autoencoders (this section says how); "
                                                 "released: install the committed weights of released/autoencoder/ "
                                                 "instead, refused unless this section, model, train_seed, data_seed, "
                                                 "data.train and synthetic are the ones they were trained with "
                                                 "(rnr/training/released.py)")
    steps: int = param(600, "optimisation steps per Weight x PE variant", ge=1)
    lr: float = param(1e-3, "Adam learning rate (the peak of the schedule)", gt=0, le=1)
    warmup_steps: int = param(0, "linear learning-rate warm-up over the first steps (0 = none)", ge=0)
    lr_final_ratio: float = param(1.0, "the learning rate decays by a half cosine to this fraction of lr at the last "
                                       "step (1 = constant, the default; docs/studies/table1-training-length.md)",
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
                                 "a restoring force against the head's random walk into the tanh bound (docs/studies/weight-head.md)", ge=0)
    height_decorrelation: float = param(0.0, "weight of a penalty on the share of the latents' variance within map "
                                             "cells that the pixels' heights alone explain (rnr.mapping.height_share; "
                                             "docs/studies/pe-what-it-does.md)", ge=0)
    colour_retention: float = param(0.1, "weight of a penalty 1 - R^2 of a linear read-out of the context pixels' colour "
                                         "from their latents (rnr.mapping.colour_probe, a ridge fit; docs/studies/"
                                         "colour-retention.md)", ge=0)
    colour_retention_level: Literal["pixel", "cell"] = param(
        "pixel", "where colour_retention fits its read-out: pixel = each context pixel's latent to its colour; cell = "
                 "each map cell's mean latent to its pixels' mean colour (what a cell of the map holds: with the "
                 "encoder's PE the pixels keep colour that their cell's average loses, docs/studies/recon-diagnostics.md "
                 "section 10)")
    surface_colour_weight: float = param(0.0, "weight of an L1 loss between the radiance field's colour at each ray's "
                                              "sensor surface point (depth back-projected) and the pixel's colour; beyond the "
                                              "paper's photometric loss (docs/studies/recon-diagnostics.md)", ge=0)
    free_space_weight: float = param(0.0, "weight of a penalty on the rendering weight each ray's samples put more than "
                                          "free_space_margin_m in front of its sensor surface (the opacity gathered in "
                                          "free space); beyond the paper's loss (docs/studies/recon-diagnostics.md, "
                                          "section 13)", ge=0)
    free_space_margin_m: float = param(0.1, "samples closer to the sensor surface than this (metres, along the ray) are "
                                            "not free space for free_space_weight", ge=0, le=1)
    diagnostics: bool = param(False, "every step, also measure how much of the latents' variance the pixels' heights explain and how much of their colour a linear read-out recovers (height_r2*, colour_r2* in the stage's report; about a tenth of a step); off: computed only where a penalty above needs it")
    photometric: PhotometricConfig = section(PhotometricConfig, "photometric augmentation of the clips (sim-to-real; off by default)")
    checkpoint_every: int = param(100, "steps between checkpoints (a killed run resumes from the last one)", ge=1)
    clips_per_step: int = param(1, "clips per step (each rays rays); torchrun processes share them, the result does not depend on their number", ge=1)


@dataclass
class TrainLocalizerConfig:
    """Training of the correlation localizers on a frozen encoder (the ``train_localizer`` stage)."""

    steps: int = param(3000, "training steps of each localizer (1500 until 2026-12-21: docs/studies/localizer-training.md)", ge=1)
    lr: float = param(1e-3, "Adam learning rate (the peak of the schedule)", gt=0, le=1)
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
