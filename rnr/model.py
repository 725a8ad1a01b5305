"""The RNR-Map++ model of one Weight x PE variant: encoder + map-conditioned renderer, and its files.

:class:`Variant` names a cell of Table I's grid; :class:`RNRMapModel` holds the encoder (F_reg's
network, eqs. 2-7) and the renderer; :func:`save_model` / :func:`load_model` write and read its
weights with the model configuration they were made with; :func:`load_variants` loads the two models
every localization and navigation stage uses (the original RNR-Map and the proposed variant).
Training lives in :mod:`rnr.training.autoencoder`.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from rnr.config import Config, ConfigError, ModelConfig, differing_keys, section_from_dict, to_dict
from rnr.data.store import SceneFrames
from rnr.errors import DataError
from rnr.inference.fast_encoder import with_inference_precision
from rnr.io.atomic import atomic_write_bytes
from rnr.io.tensor_files import check_integrity, read_tensor_file, with_integrity
from rnr.mapping import LocalMaps, MapEncoder, MapGrid, register_frames, weighted_map
from rnr.rendering import MapRenderer

MODELS_DIR = Path("models/autoencoder")
"""Where ``train_autoencoder`` writes ``<weight>_<pe>.pt`` (dvc.yaml's outs)."""


@dataclass(frozen=True)
class Variant:
    """One cell of the Weight x PE grid."""

    weight: bool
    pe: bool

    @property
    def tag(self) -> str:
        """``true_true`` etc., as in the metrics keys ``recon.<weight>_<pe>``."""
        return f"{str(self.weight).lower()}_{str(self.pe).lower()}"

    @property
    def label(self) -> str:
        if self.weight and self.pe:
            return "RNR-Map++"
        if not self.weight and not self.pe:
            return "RNR-Map"
        return "Weight only" if self.weight else "PE only"


class RNRMapModel(nn.Module):
    """Encoder and map-conditioned renderer of one variant."""

    def __init__(self, cfg: ModelConfig, variant: Variant):
        super().__init__()
        self.cfg = cfg
        self.variant = variant
        self.encoder = MapEncoder(cfg.encoder, weight=variant.weight, pe=variant.pe)
        self.renderer = MapRenderer(cfg.renderer, cfg.encoder.latent_dim)

    def build_map(self, rgb: torch.Tensor, depth: torch.Tensor, K: torch.Tensor, T_wc: torch.Tensor,
                  grid: MapGrid) -> tuple[torch.Tensor, torch.Tensor, LocalMaps]:
        """Map of a batch of frames: rgb [B, 3, H, W] in [0, 1], depth [B, H, W] m, T_wc [B, 4, 4]
        -> (M [D, U, V], N [U, V], the frames' :class:`LocalMaps`)."""
        local = register_frames(self.encoder, rgb, depth, K, T_wc, grid, self.cfg.map)
        S, N = local.S.sum(0), local.N.sum(0)
        return weighted_map(S, N), N, local


def model_path(variant: Variant, models_dir: Path = MODELS_DIR) -> Path:
    """``models/autoencoder/<weight>_<pe>.pt``."""
    return Path(models_dir) / f"{variant.tag}.pt"


def proposed_and_original(cfg: Config) -> dict[str, Variant]:
    """The two methods of Tables II-III: ``proposed`` (the top-level ``weight`` / ``pe``) and ``rnr_map``."""
    return {"proposed": Variant(cfg.weight, cfg.pe), "rnr_map": Variant(False, False)}


def frames_to_tensors(scene: SceneFrames, idx: np.ndarray) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """rgb [B, 3, H, W] in [0, 1], depth [B, H, W] metres, poses [B, 4, 4] (float32) of frames ``idx``."""
    rgb = torch.from_numpy(scene.rgb[idx]).permute(0, 3, 1, 2).float() / 255.0
    depth = torch.from_numpy(scene.depth[idx].astype(np.float32) / 1000.0)
    poses = torch.from_numpy(scene.poses[idx].astype(np.float32))
    return rgb, depth, poses


def save_model(path: Path, model: RNRMapModel, variant: Variant, cfg: ModelConfig) -> None:
    """Final weights plus the configuration they need (loads with ``weights_only=True``) and a content hash
    of both (``integrity``, :func:`rnr.io.atomic.with_integrity`: deterministic, the same weights give the
    same file)."""
    buf = io.BytesIO()
    blob = {"state": model.state_dict(), "variant": variant.tag, "model": to_dict(cfg)}
    torch.save(with_integrity(blob, unhashed=("model",)), buf)  # the configuration: load_model compares it
    atomic_write_bytes(path, buf.getvalue())


def load_model(path: Path, cfg: ModelConfig, variant: Variant) -> RNRMapModel:
    """A trained model; refuses a damaged file (its content hash not matching, a NaN or inf weight; a file
    written before models carried a hash is checked for finiteness only) and weights made for another
    variant or model configuration."""
    blob = read_tensor_file(path, "model", "train_autoencoder")
    check_integrity(path, blob, unhashed=("model",))  # no hash (an older file, in users' DVC caches): finiteness only
    if not isinstance(blob.get("state"), dict):
        raise DataError(f"{path}: not a model of this project (no weights)")
    if blob.get("variant") != variant.tag:
        raise DataError(f"{path}: weights of variant {blob.get('variant')}, expected {variant.tag}")
    try:  # a model saved before a key existed was made with that key's default
        theirs = to_dict(section_from_dict(ModelConfig, blob.get("model") or {}, "model"))
    except ConfigError as err:
        raise DataError(f"{path}: made with a model configuration this version cannot read ({err})") from None
    if theirs != to_dict(cfg):
        keys = differing_keys(theirs, to_dict(cfg), "model")
        raise DataError(f"{path}: made with a different model configuration ({', '.join(keys)})")
    model = RNRMapModel(cfg, variant)
    model.load_state_dict(blob["state"])
    model.eval()
    return model


def load_variants(cfg: Config, variants: dict[str, Variant] | None = None,
                  models_dir: Path = MODELS_DIR) -> dict[str, RNRMapModel]:
    """The trained models of ``variants`` (default :func:`proposed_and_original`), keyed like it, each with
    its encoder wrapped for ``cfg.inference`` (:func:`rnr.inference.fast_encoder.with_inference_precision`)."""
    variants = proposed_and_original(cfg) if variants is None else variants
    return {k: with_inference_precision(load_model(model_path(v, models_dir), cfg.model, v), cfg.inference)
            for k, v in variants.items()}
