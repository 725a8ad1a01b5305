"""RNR-Map++'s model: the map grid, the encoder, the renderer, and inference precision."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rnr.config.fields import param, section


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
                                               "RGB-D weights as in the encoder without PE, PE weights 0 (docs/studies/pe-what-it-does.md)")
    pe_free_dim: int = param(0, "with PE: this many of the D latent channels come from a second tower that sees RGB-D "
                                "only (the first K; norm share sqrt(K / D)), so height coding cannot crowd the appearance "
                                "out of a cell's average; 0 = one tower (the paper's eq. 7; docs/studies/recon-diagnostics.md 11)",
                             ge=0)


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
    composite: Literal["rgb", "feature"] = param("rgb", "what is alpha-composited along a ray: rgb = each sample's colour "
                                                 "(NeRF); feature = each sample's feature_dim-vector, decoded to colour "
                                                 "after compositing by a small MLP (the original RNR-Map and GSN's decoder)")
    lookup: Literal["bilinear", "normalised", "nearest"] = param(
        "bilinear", "map latent at a sample: bilinear = GSN's zero-padded bilinear interpolation; normalised = "
        "interpolated over observed cells only, their weight as one more field input; nearest = the latent of the "
        "cell that contains the sample, matching the in-cell encoding (rnr/rendering/lookup.py)")
    feature_dim: int = param(32, "size of the composited feature when composite = feature (the original RNR-Map: 128)", ge=3)
    colour_bands: int = param(0, "0 = off (GSN's MLP alone); B > 0: the colour (or feature) head also adds a linear "
                                 "read-out of the latent per height band, blended by hat functions of the height over "
                                 "B bands of [0, 3] m (a departure, rnr/rendering/field.py; studies/renderer_design)",
                              ge=0, le=32)


@dataclass
class ModelConfig:
    """Map grid, encoder and renderer of RNR-Map++ (shared by all Weight x PE variants)."""

    map: MapConfig = section(MapConfig, "map grid and registration filter")
    encoder: EncoderConfig = section(EncoderConfig, "encoder")
    renderer: RendererConfig = section(RendererConfig, "renderer")


@dataclass
class InferenceConfig:
    """Precision of the trained encoders at inference: F_reg of every map, query maps, goal and start images
    (``rnr/inference/fast_encoder.py``).  Training always runs in float32."""

    dtype: Literal["float32", "bfloat16"] = param("float32", "float32 (the reported tables) or bfloat16 autocast of the encoder's convolutions (2-3x faster on CPUs with AMX and on recent GPUs; latent cosine to float32 >= 0.99)")
    channels_last: bool = param(True, "channels-last memory for the encoder (on a Zen 3 CPU in float32: the encoder 1.3x, a localization step 1.1x faster; latents within 1e-6 of the default layout, not bit-equal)")
