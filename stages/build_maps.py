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
from stages._common import VARIANT_ARGUMENTS, paths, run_stage

ARGUMENTS = (*VARIANT_ARGUMENTS, *paths("resized", "model", "out", "metrics"))


def main(cfg: Config, weight: bool, pe: bool, resized: Path, model: Path, out: Path, metrics: Path) -> str:
    variant = Variant(weight=weight, pe=pe)
    net = with_inference_precision(load_model(model, cfg.model, variant), cfg.inference)
    scenes = {}
    for scene in load_split(resized, "test"):
        gmap, stats = build_scene_map(net, scene, cfg)
        save_map(out / f"{scene.name}.pt", gmap)
        scenes[scene.name] = stats
    freg = float(np.median([s["freg_ms_median"] for s in scenes.values()]))
    summary = {"variant": variant.tag, "inference": to_dict(cfg.inference), "freg_ms_median": round(freg, 3),
               "scenes": scenes, "empty_frames": sum(s["empty_frames"] for s in scenes.values())}
    atomic_write_json(metrics, summary)
    return f"{variant.label}: {len(scenes)} maps, F_reg median {freg:.1f} ms/frame"


if __name__ == "__main__":
    run_stage("build_maps", main, __doc__, ARGUMENTS)
