"""DVC stage ``train_localizer@<method>``: train the correlation localizer of ``rnr_map`` or ``proposed``.

Runs as one process (``python -m stages.train_localizer proposed``) or data-parallel under
``torchrun --nproc_per_node=N -m stages.train_localizer proposed`` (each process takes a share of every
step's queries, :mod:`rnr.training.localizer`); only rank 0 writes the model, checkpoint, metrics and figure.
"""

from pathlib import Path

from rnr.config import Config
from rnr.data.store import load_split
from rnr.io.atomic import atomic_write_json
from rnr.reporting.training_figures import plot_localizer_curves
from rnr.training.distributed import distributed
from rnr.training.localizer import METHODS, load_encoder, train_localizer
from stages._common import paths, run_stage

ARGUMENTS = (("method", {"choices": METHODS, "help": "rnr_map (false_false, plain rotation) or proposed"}),
             *paths("resized", "autoencoder", "model", "checkpoint", "metrics", "figure"))


def main(cfg: Config, method: str, resized: Path, autoencoder: Path, model: Path, checkpoint: Path, metrics: Path,
         figure: Path) -> str:
    with distributed(cfg.device) as ctx:
        scenes = load_split(resized, "train", cfg.runtime.scene_cache)
        summary = train_localizer(cfg, method, scenes, load_encoder(cfg, method, autoencoder), model, checkpoint,
                                  ctx=ctx)
    if not ctx.is_main:
        return f"rank {ctx.rank} of {ctx.world_size} done"
    history = summary.pop("history")
    plot_localizer_curves(history, figure, title=f"Localizer training: {method} (autoencoder "
                                                      f"{summary['variant']}, {summary['rotation']} rotation)")
    atomic_write_json(metrics, summary)
    return (f"{method} ({summary['variant']}, {summary['rotation']}): {summary['steps']} steps, "
            f"{summary['seconds_per_step']} s/step, loss {summary['first_loss']} -> {summary['final_loss']}, "
            f"held-out top-1 within 1 m {summary.get('heldout_top1_1m')}")


if __name__ == "__main__":
    run_stage("train_localizer", main, __doc__, ARGUMENTS)
