"""Renderer-design stage ``train@<design>-<variant>``: the main ``train_autoencoder`` stage's training of one
variant with the design's param changes (``studies/renderer_design/params.yaml``); resumes from its checkpoint."""

from pathlib import Path

from rnr.config import Config
from rnr.model import Variant
from studies.common import paths, run_study_stage, variant_arg
from studies.renderer_design.design import STUDY, design_config
from studies.training import train_study_model

ARGUMENTS = (("design", {"type": str, "help": "a name of the study's designs"}),
             ("variant", {"type": variant_arg, "help": "a variant tag, e.g. true_true"}),
             *paths("resized", "model", "checkpoint", "metrics"))


def main(params: Config, design: str, variant: Variant, resized: Path, model: Path, checkpoint: Path,
         metrics: Path, study: str = STUDY) -> str:
    """Train ``variant`` with design ``design`` of ``studies/<study>/params.yaml`` (studies/sim_to_real reuses it)."""
    summary = train_study_model(design_config(params, design, study), variant, resized, model, checkpoint, metrics,
                                {"design": design})
    if isinstance(summary, str):
        return summary
    return (f"{variant.label} ({variant.tag}), design {design}: {summary['steps']} steps in {summary['seconds']} s, "
            f"batch PSNR {summary['final_psnr']} dB")


if __name__ == "__main__":
    run_study_stage("studies.renderer_design.train", main, __doc__, ARGUMENTS)
