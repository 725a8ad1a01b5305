"""DVC stage ``build_maps@<weight>-<pe>``: global maps of every test scene from its 10 % map frames."""

import io
import sys
from pathlib import Path

import numpy as np
import torch

from rnr.config import Config, to_dict
from rnr.evaluation.recon import build_scene_map
from rnr.inference.fast_encoder import with_inference_precision
from rnr.io.atomic import atomic_write_bytes, atomic_write_json
from rnr.training.autoencoder import load_model, load_split
from stages._common import run_stage
from stages._variant import variant_from_argv

VARIANT = variant_from_argv(sys.argv[1:])
RESIZED = Path("data/resized")
MODEL = Path(f"models/autoencoder/{VARIANT.tag}.pt")
OUT = Path(f"data/maps/{VARIANT.tag}")
METRICS = Path(f"reports/stages/build_maps_{VARIANT.tag}.json")


def main(cfg: Config) -> str:
    model = with_inference_precision(load_model(MODEL, cfg.model, VARIANT), cfg.inference)
    scenes = {}
    for scene in load_split(RESIZED, "test"):
        gmap, stats = build_scene_map(model, scene, cfg)
        buf = io.BytesIO()
        torch.save(gmap.to_dict(), buf)
        atomic_write_bytes(OUT / f"{scene.name}.pt", buf.getvalue())
        scenes[scene.name] = stats
    freg = float(np.median([s["freg_ms_median"] for s in scenes.values()]))
    metrics = {"variant": VARIANT.tag, "inference": to_dict(cfg.inference), "freg_ms_median": round(freg, 3),
               "scenes": scenes, "empty_frames": sum(s["empty_frames"] for s in scenes.values())}
    atomic_write_json(METRICS, metrics)
    return f"{VARIANT.label}: {len(scenes)} maps, F_reg median {freg:.1f} ms/frame"


if __name__ == "__main__":
    run_stage("build_maps", main)
