"""Seed-study stage ``eval_recon@<seed>-<variant>``: Table I's Seen and Full figures of the model that
``train@<seed>-<variant>`` trained, its test maps built and rendered as the main ``build_maps`` and
``eval_recon`` stages build and render them (:func:`studies.evaluate.evaluate_model`)."""

from pathlib import Path

from rnr.config import Config
from rnr.io.atomic import atomic_write_json
from rnr.model import Variant
from studies.common import SEED_AND_VARIANT, paths, run_study_stage
from studies.evaluate import evaluate_model, recon_line

ARGUMENTS = (*SEED_AND_VARIANT, *paths("resized", "model", "metrics"))


def main(cfg: Config, train_seed: int, variant: Variant, resized: Path, model: Path, metrics: Path) -> str:
    result = {"train_seed": train_seed, **evaluate_model(cfg, variant, model, resized)}
    atomic_write_json(metrics, result)
    return f"{variant.label}, train_seed {train_seed}: {recon_line(result)}"


if __name__ == "__main__":
    run_study_stage("studies.seed_study.eval_recon", main, __doc__, ARGUMENTS)
