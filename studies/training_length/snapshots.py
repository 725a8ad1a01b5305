"""Each variant trained once to the longest step count, with the model at every shorter count written on the
way (:func:`train_with_snapshots`).

The autoencoder's learning rate is constant (by default) and every step draws its clips and rays from
``(train_seed, step)`` (:func:`rnr.training.checkpoint.step_rng`), so the first k steps of an n-step training
are the k-step training: the model a run holds at step k is, bit for bit, what ``train_autoencoder.steps=k``
trains (held by a test).  One run to the longest count therefore gives every shorter count for the cost of
evaluating it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.errors import DataError
from rnr.model import RNRMapModel, Variant, save_model
from rnr.training.autoencoder import CHECKPOINT_SECTIONS, checkpoint_config, train_autoencoder
from rnr.training.checkpoint import load_checkpoint


def checkpoint_step(checkpoint_path: Path, cfg: Config, variant: Variant) -> int:
    """The step a resumable checkpoint of this configuration holds (0 when there is none, or it would not resume)."""
    if not Path(checkpoint_path).exists():
        return 0
    try:
        return int(load_checkpoint(checkpoint_path, checkpoint_config(cfg, variant), CHECKPOINT_SECTIONS)["step"])
    except DataError:
        return 0


def snapshot_model(checkpoint_path: Path, model_path: Path, cfg: Config, variant: Variant) -> int:
    """Write the model held by a training checkpoint as a model file (what ``load_model`` reads); its step."""
    blob = load_checkpoint(checkpoint_path, checkpoint_config(cfg, variant), CHECKPOINT_SECTIONS)
    model = RNRMapModel(cfg.model, variant)
    model.load_state_dict(blob["modules"]["model"])
    save_model(model_path, model, variant, cfg.model)
    return int(blob["step"])


def lost_snapshots(checkpoint_path: Path, cfg: Config, variant: Variant, snapshots: dict[int, Path]) -> list[int]:
    """The counts of ``snapshots`` that the checkpoint has passed without their model file: a run that resumed
    from it could not write them (:func:`train_with_snapshots` refuses it; start afresh instead)."""
    done = checkpoint_step(checkpoint_path, cfg, variant)
    return sorted(k for k, path in snapshots.items() if k < done and not Path(path).is_file())


def train_with_snapshots(cfg: Config, variant: Variant, scenes: Sequence[SceneFrames], model_path: Path,
                         checkpoint_path: Path, snapshots: dict[int, Path]) -> list[dict[str, Any]]:
    """Train ``variant`` to ``cfg.train_autoencoder.steps`` in legs that end at each count of ``snapshots``
    (``{step: model file}``, every step below the total), writing the model at that step after its leg.

    Resumes from ``checkpoint_path`` like :func:`train_autoencoder`; a count the checkpoint has already
    passed must have its model file already (else :class:`DataError`: it cannot be recovered, see
    :func:`lost_snapshots`).  Returns each leg's training summary (its ``history`` removed but for the last
    leg's)."""
    tcfg = cfg.train_autoencoder
    total = tcfg.steps
    if snapshots and (tcfg.warmup_steps or tcfg.lr_final_ratio != 1.0):
        raise ValueError("train_autoencoder.lr_final_ratio / warmup_steps: a schedule over the total steps makes the "
                         "model at an earlier step differ from a run of that many steps; snapshot only a constant lr")
    bad = sorted(k for k in snapshots if not 0 < k < total)
    if bad:
        raise ValueError(f"snapshot steps {bad}: each must lie strictly between 0 and train_autoencoder.steps={total}")
    legs: list[dict[str, Any]] = []
    for k in sorted(snapshots):
        done = checkpoint_step(checkpoint_path, cfg, variant)
        if done > k:
            if not Path(snapshots[k]).is_file():
                raise DataError(f"{checkpoint_path}: already at step {done}, past {k}, and {snapshots[k]} is missing; "
                                "delete the checkpoint to train again from step 0")
            continue
        if done < k:
            summary = train_autoencoder(cfg, variant, scenes, model_path, checkpoint_path, stop_after=k - done)
            summary.pop("history")
            legs.append(summary)
        snapshot_model(checkpoint_path, snapshots[k], cfg, variant)
    legs.append(train_autoencoder(cfg, variant, scenes, model_path, checkpoint_path))
    return legs


def training_history(checkpoint_path: Path) -> list[dict[str, float]]:
    """The per-step training history a checkpoint holds (loss, batch PSNR, ...)."""
    try:
        blob = torch.load(checkpoint_path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise DataError(f"{checkpoint_path}: missing; train first") from None
    return list(blob["history"])


def stats_at(history: Sequence[dict[str, float]], k: int) -> dict[str, float]:
    """Training figures at step count ``k``: the mean loss (and, with weights, the weight logits' spread and
    share at their bound) over the last tenth of the first ``k`` steps."""
    tail = [h for h in history if h["step"] < k][-max(1, k // 10):]
    if not tail:
        raise DataError(f"no training history below step {k}")
    out = {"final_loss": round(sum(h["loss"] for h in tail) / len(tail), 5)}
    for key in ("logit_std", "logit_saturated"):
        if key in tail[0]:
            out[key] = round(sum(h[key] for h in tail) / len(tail), 4)
    return out


def model_state_equal(a: Path, b: Path) -> bool:
    """Whether two model files hold the same tensors, bit for bit."""
    sa = torch.load(a, map_location="cpu", weights_only=True)["state"]
    sb = torch.load(b, map_location="cpu", weights_only=True)["state"]
    return sa.keys() == sb.keys() and all(torch.equal(sa[n], sb[n]) for n in sa)
