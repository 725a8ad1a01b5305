"""Seed-study stage ``eval_recon@<seed>-<variant>``: Table I's Seen and Full figures of the model that
``train@<seed>-<variant>`` trained, its test maps built and rendered as the main ``build_maps`` and
``eval_recon`` stages build and render them (:func:`studies.evaluate.evaluate_model`)."""

import sys
from pathlib import Path

from rnr.config import Config
from rnr.io.atomic import atomic_write_json
from stages._common import run_stage
from studies.common import stage_args, variant_from_tag
from studies.evaluate import evaluate_model, recon_line

SEED, VARIANT = stage_args("studies.seed_study.eval_recon", sys.argv[1:],
                           {"train_seed": int, "variant": variant_from_tag})
OUT = Path("studies/seed_study")
MODEL = OUT / "models" / f"seed{SEED}" / f"{VARIANT.tag}.pt"
METRICS = OUT / "results" / f"seed{SEED}" / f"eval_recon_{VARIANT.tag}.json"


def main(cfg: Config) -> str:
    result = {"train_seed": SEED, **evaluate_model(cfg, VARIANT, MODEL)}
    atomic_write_json(METRICS, result)
    return f"{VARIANT.label}, train_seed {SEED}: {recon_line(result)}"


if __name__ == "__main__":
    run_stage("seed_study/eval_recon", main)
