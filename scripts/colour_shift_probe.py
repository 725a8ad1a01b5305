"""One-off diagnostic (docs/studies/sim-to-real.md): does a trained autoencoder render the colours in its map, or the
training world's? Table I's Full PSNR of a study's models on synthetic test scenes as recorded and under a fixed camera
response none was trained with (the maps built from the shifted frames).

    dvc repro studies/sim_to_real/dvc.yaml   # the models (DVC outputs)
    PYTHONPATH=. .venv/bin/python scripts/colour_shift_probe.py [--scenes 3] [--stride 20]
    PYTHONPATH=. .venv/bin/python scripts/colour_shift_probe.py --study renderer_design --designs paper nearest
    PYTHONPATH=. .venv/bin/python scripts/colour_shift_probe.py --study renderer_design --designs nearest --map-colour

``--map-colour`` also asks whether the *map* holds the shifted colours: the renderer_design ``map_colour`` read-outs
(fitted on six training scenes' maps as recorded) scored on the test scenes' maps built from the shifted frames, in dB
over the shifted frames' mean colour (docs/studies/recon-diagnostics.md, section 11).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import torch

from rnr.config import load_params
from rnr.data.store import load_split
from rnr.evaluation.recon import LpipsMetric, build_scene_map, evaluate_scene
from rnr.inference.fast_encoder import with_inference_precision
from rnr.model import Variant, load_model
from rnr.training.photometric import CameraResponse, apply_colour
from studies.renderer_design.design import design_config
from studies.renderer_design.map_colour import readouts, split_samples

WARM = CameraResponse((1.35, 0.95, 0.7), 1.0)
"""A warm light: red up, blue down (each channel's gain; gamma 1)."""


def shifted(scene, response: CameraResponse | None):
    """``scene`` as recorded (``response`` None) or with its colour frames under ``response``."""
    if response is None:
        return scene
    return dataclasses.replace(scene, rgb=(apply_colour(scene.rgb / 255.0, response) * 255 + 0.5).astype(np.uint8))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, default=3, help="the first this many test scenes")
    parser.add_argument("--stride", type=int, default=20, help="Full set: every stride-th frame")
    parser.add_argument("--study", default="sim_to_real", help="the study whose models/<design>/<variant>.pt are read")
    parser.add_argument("--designs", nargs="+", default=["baseline", "photometric"], help="designs of that study")
    parser.add_argument("--variant", default="true_true", help="<weight>_<pe> (true_true: RNR-Map++)")
    parser.add_argument("--map-colour", action="store_true", help="also the map_colour read-outs on the shifted maps")
    parser.add_argument("--threads", type=int, default=2, help="torch threads (1 beside a running training: two "
                                                                 "2-thread processes on 2 cores ran it 4x slower)")
    args = parser.parse_args()
    weight, pe = (part == "true" for part in args.variant.split("_"))
    torch.set_num_threads(args.threads)
    params = load_params()
    scenes = load_split(Path("data/resized"), "test")[:args.scenes]
    for design in args.designs:
        cfg = design_config(params, design, args.study)
        recon = dataclasses.replace(cfg.eval_recon, full_stride=args.stride, max_seen=1)
        cfg = dataclasses.replace(cfg, eval_recon=recon)
        path = Path(f"studies/{args.study}/models/{design}/{args.variant}.pt")
        model = with_inference_precision(load_model(path, cfg.model, Variant(weight, pe)), cfg.inference)
        for label, response in (("recorded", None), ("warm", WARM)):
            rows = []
            for scene in (shifted(s, response) for s in scenes):
                gmap, _ = build_scene_map(model, scene, cfg)
                full = evaluate_scene(model, gmap, scene, cfg, LpipsMetric(False))["full"]
                rows.append((full["psnr"], full["oracle_psnr"], full["frames"]))
            r = np.array(rows)
            print(f"{design:<18} {label:<9} Full {r[:, 0].mean():.2f} dB, mean colour {r[:, 1].mean():.2f} dB, "
                  f"over it {r[:, 0].mean() - r[:, 1].mean():+.2f} dB ({int(r[:, 2].sum())} frames)", flush=True)
        if args.map_colour:
            train = split_samples(cfg, model, list(load_split(Path("data/resized"), "train"))[:6], stride=10)
            for label, response in (("recorded", None), ("warm", WARM)):  # the read-outs' training maps once
                r = readouts(train, split_samples(cfg, model, [shifted(s, response) for s in scenes], stride=10))
                over = {k: r[k] - r["mean_colour"] for k in ("cell_1", "cell_uniform_1", "field", "table1") if k in r}
                print(f"{design:<18} {label:<9} map_colour over the mean colour: "
                      + ", ".join(f"{k} {v:+.2f} dB" for k, v in over.items()), flush=True)


if __name__ == "__main__":
    main()
