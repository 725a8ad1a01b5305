"""DVC stage ``train_autoencoder@<weight>-<pe>``: train one Weight x PE variant of RNR-Map++.

Runs as one process (``python -m stages.train_autoencoder true true``) or data-parallel under
``torchrun --nproc_per_node=N -m stages.train_autoencoder true true`` (see
:mod:`rnr.training.distributed`); only rank 0 writes the model, checkpoint, metrics and figure.
With ``train_autoencoder.init: released`` it installs the committed weights of ``--released`` instead of training
(:mod:`rnr.training.released`; the metrics and the loss figure are the release's).
"""

from pathlib import Path

from rnr.config import Config
from rnr.data.store import load_split
from rnr.io.atomic import atomic_write_json
from rnr.model import Variant
from rnr.reporting.figures import plot_loss_curve
from rnr.training.autoencoder import train_autoencoder
from rnr.training.distributed import distributed
from rnr.training.released import install_release
from stages._common import VARIANT_ARGUMENTS, paths, run_stage

ARGUMENTS = (*VARIANT_ARGUMENTS, *paths("resized", "released", "model", "checkpoint", "metrics", "figure"))
SATURATED_WARNING = 0.5  # share of logits at the bound over the last tenth of training that the summary flags


def main(cfg: Config, weight: bool, pe: bool, resized: Path, released: Path, model: Path, checkpoint: Path,
         metrics: Path, figure: Path) -> str:
    variant = Variant(weight=weight, pe=pe)
    if cfg.train_autoencoder.init == "released":
        return install(cfg, variant, resized, released, model, checkpoint, metrics, figure)
    with distributed(cfg.device) as ctx:
        scenes = load_split(resized, "train", cfg.runtime.scene_cache)
        summary = train_autoencoder(cfg, variant, scenes, model, checkpoint, ctx=ctx)
    if not ctx.is_main:
        return f"rank {ctx.rank} of {ctx.world_size} done"
    history = summary.pop("history")
    plot_loss_curve(history, figure, title=f"Autoencoder training: {variant.label} (weight={variant.weight}, "
                                           f"pe={variant.pe})")
    atomic_write_json(metrics, summary)
    return (f"{variant.label} ({variant.tag}): {summary['steps']} steps in {summary['seconds']} s "
            f"({summary['seconds_per_step']} s/step) on {ctx.world_size} x {ctx.device.type}, "
            f"final loss {summary['final_loss']}, batch PSNR {summary['final_psnr']} dB{weight_head_text(summary)}"
            + (f", latents' height R² within cells {summary['height_r2_cell']}" if "height_r2_cell" in summary else "")
            + (f", colour R² from latents {summary['colour_r2']}" if "colour_r2" in summary else ""))


def install(cfg: Config, variant: Variant, resized: Path, released: Path, model: Path, checkpoint: Path,
            metrics: Path, figure: Path) -> str:
    """``init: released``: the release's model file, metrics and loss curve (no training)."""
    summary = install_release(released, variant, cfg, model, checkpoint, resized)
    history = summary.pop("history")
    plot_loss_curve(history, figure, title=f"Autoencoder training (released): {variant.label} "
                                           f"(weight={variant.weight}, pe={variant.pe})")
    atomic_write_json(metrics, summary)
    rel = summary["release"]
    data = "" if rel.get("data_matches", True) else (
        "; WARNING: this run's training split differs from the one it was trained on (sha256), see its provenance")
    return (f"{variant.label} ({variant.tag}): released weights installed from {rel['file']} ({rel['steps']} steps, "
            f"profile {rel['profile']}, commit {rel['commit']}, {rel['seconds']} s of training){data}")


def weight_head_text(summary: dict) -> str:
    """The summary's weight-head part ('' without weights), flagging a head stuck at its bound."""
    if "logit_std" not in summary:
        return ""
    text = f", weight logit std {summary['logit_std']} ({summary['logit_saturated']:.0%} at the bound"
    if summary["logit_saturated"] > SATURATED_WARNING:
        text += "; the weight head is stuck at its bound, docs/studies/weight-head.md"
    return text + ")"


if __name__ == "__main__":
    run_stage("train_autoencoder", main, __doc__, ARGUMENTS)
