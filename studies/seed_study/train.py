"""Seed-study stage ``train@<seed>-<variant>``: the main ``train_autoencoder`` stage's training of one variant
with ``train_seed=<seed>`` (initial weights, clips, rays), every other param and the data params.yaml's.

Resumes from its checkpoint (a persistent output) like the main stage; run one at a time with nothing else on
the CPU (training uses every core)."""

import sys
from pathlib import Path

from rnr.config import Config
from rnr.data.store import load_split
from rnr.io.atomic import atomic_write_json
from rnr.training.autoencoder import train_autoencoder
from rnr.training.distributed import distributed
from stages._common import run_stage
from studies.common import RESIZED, stage_args, variant_from_tag, with_changes

SEED, VARIANT = stage_args("studies.seed_study.train", sys.argv[1:],
                           {"train_seed": int, "variant": variant_from_tag})
OUT = Path("studies/seed_study")
MODEL = OUT / "models" / f"seed{SEED}" / f"{VARIANT.tag}.pt"
CHECKPOINT = OUT / "checkpoints" / f"seed{SEED}" / f"{VARIANT.tag}.ckpt"
METRICS = OUT / "results" / f"seed{SEED}" / f"train_{VARIANT.tag}.json"


def main(params: Config) -> str:
    cfg = with_changes(params, {"train_seed": SEED})
    with distributed(cfg.device) as ctx:
        scenes = load_split(RESIZED, "train", cfg.runtime.scene_cache)
        summary = train_autoencoder(cfg, VARIANT, scenes, MODEL, CHECKPOINT, ctx=ctx)
    if not ctx.is_main:
        return f"rank {ctx.rank} of {ctx.world_size} done"
    summary.pop("history")
    atomic_write_json(METRICS, {"train_seed": SEED, "variant": VARIANT.tag, **summary})
    return (f"{VARIANT.label} ({VARIANT.tag}), train_seed {SEED}: {summary['steps']} steps in {summary['seconds']} s, "
            f"final loss {summary['final_loss']}, batch PSNR {summary['final_psnr']} dB")


if __name__ == "__main__":
    run_stage("seed_study/train", main)
