"""Real-scene stage ``localization``: Table II's methods on the real fixture scene with the main pipeline's trained
autoencoders (``--autoencoders``) and localizers (``--localizers``).  The scene's maps are built from its uniformly
sampled 10 % frames and every frame is localized as one sequence with noisy relative-pose odometry; the figures
go to ``--metrics``."""

from pathlib import Path

import numpy as np

from rnr.config import Config
from rnr.evaluation.localization import evaluation_frames, noisy_odometry, run_sequence, summarise
from rnr.evaluation.recon import build_scene_map
from rnr.io.atomic import atomic_write_json
from rnr.localization.localizer import load_localizer
from rnr.localization.pose import planar_pose
from rnr.model import Variant, load_model
from studies.common import paths, run_study_stage
from studies.real_scene.scene import load_fixture

ARGUMENTS = paths("fixture", "autoencoders", "localizers", "metrics")


def main(cfg: Config, fixture: Path, autoencoders: Path, localizers: Path, metrics: Path) -> str:
    scene, info = load_fixture(fixture, cfg)
    frames = evaluation_frames(scene, 1)
    truth = planar_pose(scene.poses[frames])
    ev = cfg.eval_localization
    odo = noisy_odometry(truth, ev.odometry_noise_xy, ev.odometry_noise_yaw_deg, np.random.default_rng(cfg.data_seed))
    travel = float(np.linalg.norm(np.diff(truth[:, :2], axis=0), axis=1).sum())
    out = {"scene": fixture.name, "frames": len(frames), "map_frames": int(len(scene.map_frames)),
           "gravity": info["gravity"], "travel_m": travel, "methods": {}}
    for key, variant, prefix in (("rnr_map", Variant(False, False), "rnr_map"),
                                 ("proposed", Variant(cfg.weight, cfg.pe), "rnr_map_pp")):
        model = load_model(autoencoders / f"{variant.tag}.pt", cfg.model, variant)
        gmap, stats = build_scene_map(model, scene, cfg)
        out[f"observed_cells_{key}"] = stats["observed_cells"]
        for suffix, pf in (("", None), ("_pf", cfg.particle_filter)):
            loc = load_localizer(localizers / f"{key}.pt", model.encoder, gmap, scene.K, cfg.localizer,
                                 pf, seed=cfg.data_seed)
            out["methods"][prefix + suffix] = summarise(run_sequence(loc, scene, frames, odo), ev.success_m)
    atomic_write_json(metrics, out)
    return (f"{len(frames)} frames over {out['travel_m']:.2f} m; "
            + ", ".join(f"{m} {s['e_dist']:.2f} m" for m, s in out["methods"].items()))


if __name__ == "__main__":
    run_study_stage("studies.real_scene.localization", main, __doc__, ARGUMENTS)
