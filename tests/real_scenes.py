"""Helpers of the real-scene tests (``data.real``, ``eval_real``): a tiny configuration on the SUN3D fixture, tiny
untrained models and localizers saved as the training stages save theirs, and damaged copies of the fixture."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import torch

from rnr.config import Config, from_dict
from rnr.localization.net import LocalizationNet, save_localizer
from rnr.model import RNRMapModel, Variant, save_model
from rnr.reporting.recon_table import VARIANT_ORDER, recon_metrics

SCENE = "scene_sun3d_studyroom"
CORRELATION = ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf")
"""Table II's correlation rows on a real scene (beside map_centre)."""
TINY = {"model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 4, "pe_bands": 2},
                  "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8}},
        "localizer": {"window": 8, "rotations": 4, "feature_dim": 4, "unet_width": 4, "unet_levels": 1,
                      "head_width": 4},
        "particle_filter": {"particles": 64}, "eval_recon": {"lpips": False},
        "eval_real": {"max_frames": 8, "full_frames": 4}}


def deep_update(base: dict, overlay: dict) -> dict:
    out = dict(base)
    for k, v in overlay.items():
        out[k] = deep_update(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def tiny_config(root: Path, scene: str = SCENE, **sections: dict) -> Config:
    """The tiny sizes with ``data.real`` the one scene ``root``/``scene``, ``sections`` merged over them."""
    return from_dict(deep_update(deep_update(TINY, {"data": {"real": [{"root": str(root), "scene": scene}]}}),
                                 sections))


def variant_of(tag: str) -> Variant:
    weight, pe = (flag == "true" for flag in tag.split("_"))
    return Variant(weight, pe)


def save_tiny_models(cfg: Config, folder: Path) -> tuple[Path, Path]:
    """Untrained models of the four variants (``<folder>/autoencoder/<tag>.pt``) and the two localizers
    (``<folder>/localizer/{rnr_map,proposed}.pt``), seeded; returns the two folders."""
    torch.manual_seed(0)
    for tag in VARIANT_ORDER:
        save_model(folder / "autoencoder" / f"{tag}.pt", RNRMapModel(cfg.model, variant_of(tag)), variant_of(tag),
                   cfg.model)
    latent = cfg.model.encoder.latent_dim
    for key, rotation, variant in (("rnr_map", "plain", Variant(False, False)),
                                   ("proposed", "weighted", Variant(cfg.weight, cfg.pe))):
        save_localizer(folder / "localizer" / f"{key}.pt", LocalizationNet(cfg.localizer, latent, rotation), key,
                       variant, cfg.localizer)
    return folder / "autoencoder", folder / "localizer"


def write_manifest(path: Path, source: str = "synthetic", train_scenes: tuple[str, ...] = ()) -> Path:
    """A prepared manifest whose training split holds ``train_scenes`` from ``source``."""
    path.write_text(json.dumps({"splits": {"train": {"source": source,
                                                     "scenes": [{"name": n} for n in train_scenes]}}}))
    return path


def copy_scene(src: Path, dst_root: Path, frames: int, depth: Callable[[np.ndarray], np.ndarray] | None = None,
               name: str = SCENE) -> Path:
    """The first ``frames`` frames of the export folder ``src`` as ``dst_root/<name>``, each depth image passed
    through ``depth`` (uint16 [H, W] mm -> the same) when given; returns ``dst_root``."""
    dst = dst_root / name
    shutil.copytree(src / "intrinsic", dst / "intrinsic")
    for kind in ("color", "depth", "pose"):
        (dst / kind).mkdir(parents=True)
    for i in range(frames):
        shutil.copy(src / "color" / f"{i}.jpg", dst / "color" / f"{i}.jpg")
        shutil.copy(src / "pose" / f"{i}.txt", dst / "pose" / f"{i}.txt")
        image = cv2.imread(str(src / "depth" / f"{i}.png"), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(dst / "depth" / f"{i}.png"), image if depth is None else depth(image))
    return dst_root


def real_json(scene="scene_a", psnr=13.0):
    """A scene's file as eval_real writes it (recon through recon_metrics, as the stage does)."""
    results = {}
    for k, tag in enumerate(VARIANT_ORDER):
        row = {"psnr": psnr + 0.3 * k, "ssim": 0.4 + 0.01 * k, "oracle_psnr": 12.5, "oracle_ssim": 0.35,
               "psnr_over_oracle": psnr + 0.3 * k - 12.5, "depth_abs_m": 0.8 - 0.1 * k, "depth_abs_rel": 0.3,
               "frames": 5}
        results[tag] = {"seen": dict(row, frames=2), "full": dict(row, stride=6, map_gain_db=1.5),
                        "observed_cells_median": 150}
    loc = {m: {"e_dist": 1.0 + k, "e_ori": 20.0 + k, "rr": 0.3 - 0.05 * k, "ms": 12.0, "e_dist_median": 0.9,
               "frames": 50} for k, m in enumerate(CORRELATION)}
    loc["map_centre"] = {"e_dist": 2.2, "e_ori": None, "rr": 0.1, "ms": None, "e_dist_median": 2.0, "frames": 50}
    return {"scene": scene, "folder": f"../x/{scene}", "up": "auto", "frames": 50, "source_frames": 50,
            "dropped": {}, "map_frames": 5, "full_stride": 6, "gravity": {"mode": "auto", "up": [0, 0, 1]},
            "travel_m": 6.1, "lpips_reason": "off", "recon": recon_metrics(results)["recon"],
            "maps": {t: {"observed_cells": 150} for t in VARIANT_ORDER}, "proposed": "true_true",
            "localization": loc, "seconds": 42.5}
