"""DVC stage ``train_localizer@<method>``: train the correlation localizer of ``rnr_map`` or ``proposed``.

Runs as one process (``python -m stages.train_localizer proposed``) or data-parallel under
``torchrun --nproc_per_node=N -m stages.train_localizer proposed`` (each process takes a share of every
step's queries, :mod:`rnr.training.localizer`); only rank 0 writes the model, checkpoint, metrics and figure.
"""

import sys
from pathlib import Path

from rnr.config import Config
from rnr.io.atomic import atomic_write_json
from rnr.training.autoencoder import load_split
from rnr.training.distributed import distributed
from rnr.training.localizer import METHODS, load_encoder, plot_localizer_curves, train_localizer
from stages._common import run_stage

if len(sys.argv) != 2 or sys.argv[1] not in METHODS:
    sys.exit(f"usage: python -m stages.train_localizer <method: {' | '.join(METHODS)}>")
METHOD = sys.argv[1]
RESIZED = Path("data/resized")
MODEL = Path(f"models/localizer/{METHOD}.pt")
CHECKPOINT = Path(f"checkpoints/localizer/{METHOD}.ckpt")
METRICS = Path(f"reports/stages/train_localizer_{METHOD}.json")
FIGURE = Path(f"reports/figures/loss_localizer_{METHOD}.png")


def main(cfg: Config) -> str:
    with distributed(cfg.device) as ctx:
        scenes = load_split(RESIZED, "train", cfg.runtime.scene_cache)
        summary = train_localizer(cfg, METHOD, scenes, load_encoder(cfg, METHOD), MODEL, CHECKPOINT, ctx=ctx)
    if not ctx.is_main:
        return f"rank {ctx.rank} of {ctx.world_size} done"
    history = summary.pop("history")
    plot_localizer_curves(history, FIGURE, title=f"Localizer training: {METHOD} (autoencoder {summary['variant']}, "
                                                 f"{summary['rotation']} rotation)")
    atomic_write_json(METRICS, summary)
    return (f"{METHOD} ({summary['variant']}, {summary['rotation']}): {summary['steps']} steps, "
            f"{summary['seconds_per_step']} s/step, loss {summary['first_loss']} -> {summary['final_loss']}, "
            f"held-out top-1 within 1 m {summary.get('heldout_top1_1m')}")


if __name__ == "__main__":
    run_stage("train_localizer", main)
