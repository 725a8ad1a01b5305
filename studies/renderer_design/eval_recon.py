"""Renderer-design stage ``eval_recon@<design>-<variant>``: Table I's Seen and Full figures of the model that
``train@<design>-<variant>`` trained (:func:`studies.evaluate.evaluate_model`, the design's renderer)."""

from pathlib import Path

from rnr.config import Config
from rnr.io.atomic import atomic_write_json
from rnr.model import Variant
from studies.common import paths, run_study_stage, variant_arg
from studies.evaluate import evaluate_model, recon_line
from studies.renderer_design.design import STUDY, design_config

ARGUMENTS = (("design", {"type": str, "help": "a name of the study's designs"}),
             ("variant", {"type": variant_arg, "help": "a variant tag, e.g. true_true"}),
             *paths("resized", "model", "metrics"))


def main(params: Config, design: str, variant: Variant, resized: Path, model: Path, metrics: Path,
         study: str = STUDY) -> str:
    """Table I of the model of design ``design`` of ``studies/<study>/params.yaml`` (studies/sim_to_real reuses it)."""
    result = {"design": design, **evaluate_model(design_config(params, design, study), variant, model, resized)}
    atomic_write_json(metrics, result)
    return f"{variant.label}, design {design}: {recon_line(result)}"


if __name__ == "__main__":
    run_study_stage("studies.renderer_design.eval_recon", main, __doc__, ARGUMENTS)
