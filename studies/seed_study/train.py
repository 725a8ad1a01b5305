"""Seed-study stage ``train@<seed>-<variant>``: the main ``train_autoencoder`` stage's training of one variant
with ``train_seed=<seed>`` (initial weights, clips, rays); every other param, and the data, params.yaml's.

Resumes from its checkpoint (a persistent output) like the main stage; run one at a time with nothing else on
the CPU (training uses every core)."""

from pathlib import Path

from rnr.config import Config
from rnr.model import Variant
from studies.common import SEED_AND_VARIANT, paths, run_study_stage, with_changes
from studies.training import train_study_model

ARGUMENTS = (*SEED_AND_VARIANT, *paths("resized", "model", "checkpoint", "metrics"))


def main(params: Config, train_seed: int, variant: Variant, resized: Path, model: Path, checkpoint: Path,
         metrics: Path) -> str:
    cfg = with_changes(params, {"train_seed": train_seed})
    summary = train_study_model(cfg, variant, resized, model, checkpoint, metrics, {"train_seed": train_seed})
    if isinstance(summary, str):
        return summary
    return (f"{variant.label} ({variant.tag}), train_seed {train_seed}: {summary['steps']} steps in "
            f"{summary['seconds']} s, final loss {summary['final_loss']}, batch PSNR {summary['final_psnr']} dB")


if __name__ == "__main__":
    run_study_stage("studies.seed_study.train", main, __doc__, ARGUMENTS)
