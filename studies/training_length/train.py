"""Training-length stage ``train@<variant>``: one training of ``variant`` to the longest count of
``studies/training_length/params.yaml``'s ``steps`` (``train_autoencoder.steps`` changed in memory), writing the
model at every shorter count on the way (:func:`studies.training_length.snapshots.train_with_snapshots`).

Its checkpoint and the snapshots persist in ``--work`` (``checkpoints/<variant>/``), so an interrupted run
resumes; the models go to ``--models`` as ``<steps>.pt``, each count's training figures to ``--metrics`` and the
per-step history (loss, batch PSNR) to ``--history``."""

import shutil
from pathlib import Path

from rnr.config import Config, ConfigError
from rnr.data.store import load_split
from rnr.io.atomic import atomic_write_json
from rnr.model import Variant
from rnr.training.distributed import distributed
from studies.common import paths, run_study_stage, study_params, variant_arg, with_changes
from studies.training_length.snapshots import lost_snapshots, stats_at, train_with_snapshots, training_history

ARGUMENTS = (("variant", {"type": variant_arg, "help": "false_false, false_true, true_false or true_true"}),
             *paths("resized", "models", "work", "metrics", "history"))


def main(params: Config, variant: Variant, resized: Path, models: Path, work: Path, metrics: Path,
         history: Path) -> str:
    steps = sorted(study_params("training_length", {"steps": int})["steps"])
    if steps[0] <= 0:
        raise ConfigError(f"studies/training_length/params.yaml: steps {steps}: every count must be positive")
    total = steps[-1]
    cfg = with_changes(params, {"train_autoencoder.steps": total})
    if len(steps) > 1 and (cfg.train_autoencoder.warmup_steps or cfg.train_autoencoder.lr_final_ratio != 1.0):
        raise ConfigError("train_autoencoder.warmup_steps / lr_final_ratio: with a learning-rate schedule over the "
                          "longest run the model at a shorter count is not that count's training; study one count")
    checkpoint = work / "train.ckpt"
    snapshots = {k: work / f"step{k}.pt" for k in steps[:-1]}
    lost = lost_snapshots(checkpoint, cfg, variant, snapshots)
    if lost:
        print(f"training_length/train: {checkpoint} is past steps {lost} without their snapshots: training afresh")
        checkpoint.unlink()
    with distributed(cfg.device) as ctx:
        if ctx.world_size > 1:
            raise ConfigError("the training-length study trains in one process (its snapshots are not shared)")
        scenes = load_split(resized, "train", cfg.runtime.scene_cache)
        legs = train_with_snapshots(cfg, variant, scenes, models / f"{total}.pt", checkpoint, snapshots)
    for k, path in snapshots.items():
        shutil.copyfile(path, models / f"{k}.pt")
    per_step = training_history(checkpoint)
    atomic_write_json(history, [{key: h[key] for key in ("step", "loss", "psnr")} for h in per_step])
    atomic_write_json(metrics,
                      {"variant": variant.tag, "train_seed": cfg.train_seed, "steps": steps,
                       "seconds": [leg["seconds"] for leg in legs],
                       "seconds_per_step": [leg["seconds_per_step"] for leg in legs],
                       "at": {str(k): stats_at(per_step, k) for k in steps}})
    return (f"{variant.label} ({variant.tag}): trained to {total} steps in {sum(leg['seconds'] for leg in legs):.0f} s "
            f"({len(legs)} legs), models at {steps} steps")


if __name__ == "__main__":
    run_study_stage("studies.training_length.train", main, __doc__, ARGUMENTS)
