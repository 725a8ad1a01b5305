"""The studies' training step: the main ``train_autoencoder`` stage's training of one variant under a study's
config, its summary written without the history."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rnr.config import Config
from rnr.data.store import load_split
from rnr.io.atomic import atomic_write_json
from rnr.model import Variant
from rnr.training.autoencoder import train_autoencoder
from rnr.training.distributed import distributed


def train_study_model(cfg: Config, variant: Variant, resized: Path, model: Path, checkpoint: Path, metrics: Path,
                      labels: dict[str, Any]) -> dict[str, Any] | str:
    """Train ``variant`` on ``resized``'s train split with ``cfg`` (resuming from ``checkpoint``), write the model
    and ``metrics`` (``labels`` + the variant's tag + the training summary); returns the summary, or on a torchrun
    rank other than 0 the line that rank prints."""
    with distributed(cfg.device) as ctx:
        scenes = load_split(resized, "train", cfg.runtime.scene_cache)
        summary = train_autoencoder(cfg, variant, scenes, model, checkpoint, ctx=ctx)
    if not ctx.is_main:
        return f"rank {ctx.rank} of {ctx.world_size} done"
    summary.pop("history")
    atomic_write_json(metrics, {**labels, "variant": variant.tag, **summary})
    return summary
