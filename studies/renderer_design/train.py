"""Renderer-design stage ``train@<design>-<variant>``: the main ``train_autoencoder`` stage's training of one
variant with the design's param changes (``studies/renderer_design/params.yaml``); resumes from its checkpoint."""

from pathlib import Path

from rnr.config import Config
from rnr.data.store import load_split
from rnr.io.atomic import atomic_write_json
from rnr.model import Variant
from rnr.training.autoencoder import train_autoencoder
from rnr.training.distributed import distributed
from studies.common import paths, run_study_stage, variant_arg
from studies.renderer_design.design import design_config

ARGUMENTS = (("design", {"type": str, "help": "a name of the study's designs"}),
             ("variant", {"type": variant_arg, "help": "a variant tag, e.g. true_true"}),
             *paths("resized", "model", "checkpoint", "metrics"))


def main(params: Config, design: str, variant: Variant, resized: Path, model: Path, checkpoint: Path,
         metrics: Path) -> str:
    cfg = design_config(params, design)
    with distributed(cfg.device) as ctx:
        scenes = load_split(resized, "train", cfg.runtime.scene_cache)
        summary = train_autoencoder(cfg, variant, scenes, model, checkpoint, ctx=ctx)
    if not ctx.is_main:
        return f"rank {ctx.rank} of {ctx.world_size} done"
    summary.pop("history")
    atomic_write_json(metrics, {"design": design, "variant": variant.tag, **summary})
    return (f"{variant.label} ({variant.tag}), design {design}: {summary['steps']} steps in {summary['seconds']} s, "
            f"batch PSNR {summary['final_psnr']} dB")


if __name__ == "__main__":
    run_study_stage("studies.renderer_design.train", main, __doc__, ARGUMENTS)
