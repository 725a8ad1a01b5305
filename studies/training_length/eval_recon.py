"""Training-length stage ``eval_recon@<steps>-<variant>``: Table I's Seen and Full figures of the model that
``train@<variant>`` held at ``<steps>`` steps, evaluated as the main ``build_maps`` and ``eval_recon`` stages
evaluate (:func:`studies.evaluate.evaluate_model`)."""

from pathlib import Path

from rnr.config import Config
from rnr.io.atomic import atomic_write_json
from rnr.model import Variant
from studies.common import paths, run_study_stage, variant_arg
from studies.evaluate import evaluate_model, recon_line

ARGUMENTS = (("steps", {"type": int, "help": "the step count of the model"}),
             ("variant", {"type": variant_arg, "help": "false_false, false_true, true_false or true_true"}),
             *paths("resized", "model", "metrics"))


def main(cfg: Config, steps: int, variant: Variant, resized: Path, model: Path, metrics: Path) -> str:
    result = {"steps": steps, **evaluate_model(cfg, variant, model, resized)}
    atomic_write_json(metrics, result)
    return f"{variant.label} at {steps} steps: {recon_line(result)}"


if __name__ == "__main__":
    run_study_stage("studies.training_length.eval_recon", main, __doc__, ARGUMENTS)
