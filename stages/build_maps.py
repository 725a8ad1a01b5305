"""DVC stage ``build_maps@<weight>-<pe>``: global maps of every test scene from its 10 % map frames."""

from pathlib import Path

import numpy as np

from rnr.config import Config, to_dict
from rnr.data.store import load_split
from rnr.evaluation.recon import build_scene_map
from rnr.inference.fast_encoder import with_inference_precision
from rnr.io.atomic import atomic_write_json
from rnr.mapping.fusion import save_map
from rnr.model import Variant, load_model
from stages._common import VARIANT_ARGUMENTS, run_stage

RESIZED = Path("data/resized")


def main(cfg: Config, weight: bool, pe: bool) -> str:
    variant = Variant(weight=weight, pe=pe)
    model_path = Path(f"models/autoencoder/{variant.tag}.pt")
    out_dir = Path(f"data/maps/{variant.tag}")
    metrics_path = Path(f"reports/stages/build_maps_{variant.tag}.json")
    model = with_inference_precision(load_model(model_path, cfg.model, variant), cfg.inference)
    scenes = {}
    for scene in load_split(RESIZED, "test"):
        gmap, stats = build_scene_map(model, scene, cfg)
        save_map(out_dir / f"{scene.name}.pt", gmap)
        scenes[scene.name] = stats
    freg = float(np.median([s["freg_ms_median"] for s in scenes.values()]))
    metrics = {"variant": variant.tag, "inference": to_dict(cfg.inference), "freg_ms_median": round(freg, 3),
               "scenes": scenes, "empty_frames": sum(s["empty_frames"] for s in scenes.values())}
    atomic_write_json(metrics_path, metrics)
    return f"{variant.label}: {len(scenes)} maps, F_reg median {freg:.1f} ms/frame"


if __name__ == "__main__":
    run_stage("build_maps", main, __doc__, VARIANT_ARGUMENTS)
