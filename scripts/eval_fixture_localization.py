"""Table II's methods on the real RGB-D fixture (50 SUN3D frames in ScanNet's export layout).

Not a DVC stage: the fixture lives outside the repository (``../shared/fixtures``).  Uses the trained
default models (run ``dvc repro train_localizer`` first), resizes the scene like the ``resize`` stage
(gravity estimated: SUN3D is not z-up), builds the maps from its uniformly sampled 10 % frames and
localizes every frame as one sequence with noisy relative-pose odometry.  Writes
``reports/fixture_localization.json``.

    python scripts/eval_fixture_localization.py [--root ../shared/fixtures/scannet_sun3d_studyroom/export]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from rnr.config import load_params
from rnr.evaluation.fixture_recon import load_real_scene
from rnr.evaluation.localization import evaluation_frames, noisy_odometry, run_sequence, summarise
from rnr.evaluation.recon import build_scene_map
from rnr.io.atomic import atomic_write_json
from rnr.localization.localizer import load_localizer
from rnr.localization.pose import planar_pose
from rnr.model import Variant, load_model

NAME = "scene_sun3d_studyroom"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=Path("../shared/fixtures/scannet_sun3d_studyroom/export"))
    ap.add_argument("--out", type=Path, default=Path("reports/fixture_localization.json"))
    args = ap.parse_args()
    cfg = load_params()
    scene, info = load_real_scene(args.root, NAME, cfg)
    frames = evaluation_frames(scene, 1)
    truth = planar_pose(scene.poses[frames])
    odo = noisy_odometry(truth, cfg.eval_localization.odometry_noise_xy, cfg.eval_localization.odometry_noise_yaw_deg,
                         np.random.default_rng(cfg.data_seed))
    out = {"scene": NAME, "frames": len(frames), "map_frames": int(len(scene.map_frames)), "gravity": info["gravity"],
           "travel_m": float(np.linalg.norm(np.diff(truth[:, :2], axis=0), axis=1).sum()), "methods": {}}
    for key, variant, prefix in (("rnr_map", Variant(False, False), "rnr_map"),
                                 ("proposed", Variant(cfg.weight, cfg.pe), "rnr_map_pp")):
        model = load_model(Path(f"models/autoencoder/{variant.tag}.pt"), cfg.model, variant)
        gmap, stats = build_scene_map(model, scene, cfg)
        out[f"observed_cells_{key}"] = stats["observed_cells"]
        for suffix, pf in (("", None), ("_pf", cfg.particle_filter)):
            loc = load_localizer(Path(f"models/localizer/{key}.pt"), model.encoder, gmap, scene.K, cfg.localizer,
                                 pf, seed=cfg.data_seed)
            out["methods"][prefix + suffix] = summarise(run_sequence(loc, scene, frames, odo),
                                                        cfg.eval_localization.success_m)
    atomic_write_json(args.out, out)
    print(json.dumps({m: {k: round(v, 3) for k, v in s.items()} for m, s in out["methods"].items()}))
    print(f"fixture: {len(frames)} frames over {out['travel_m']:.2f} m -> {args.out}")


if __name__ == "__main__":
    main()
