"""Table I against training length: each variant trained once to the longest step count, and the model
at every shorter count evaluated from the same run.

The autoencoder's learning rate is constant and every step draws its clips and rays from
``(seed, step)`` (:func:`rnr.training.checkpoint.step_rng`), so the first k steps of an n-step training
are the k-step training: the model a run holds at step k is, bit for bit, what
``train_autoencoder.steps=k`` trains (held by a test).  One run to the longest count therefore gives
every shorter count for the cost of evaluating it.

Each step count has a lane ``<runs>/steps<K>`` (a seed-study lane, :func:`rnr.evaluation.seed_study.prepare_lane`,
with ``train_autoencoder.steps=K``): the longest lane trains, each shorter lane receives the snapshot of its
count as its model, and ``build_maps`` and ``eval_recon`` run in every lane as they run in the repository.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from rnr.config import Config
from rnr.data.store import SceneFrames
from rnr.errors import DataError
from rnr.evaluation.seed_study import BASELINE, read_results
from rnr.model import RNRMapModel, Variant, save_model
from rnr.reporting.recon_table import PAPER_TABLE_I, VARIANT_LABELS, VARIANT_ORDER
from rnr.training.autoencoder import CHECKPOINT_SECTIONS, checkpoint_config, train_autoencoder
from rnr.training.checkpoint import load_checkpoint


def lane_for_steps(runs: Path, steps: int) -> Path:
    """The lane of one step count under ``runs``."""
    return Path(runs) / f"steps{int(steps)}"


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


def train_with_snapshots(cfg: Config, variant: Variant, scenes: Sequence[SceneFrames], model_path: Path,
                         checkpoint_path: Path, snapshots: dict[int, Path]) -> list[dict[str, Any]]:
    """Train ``variant`` to ``cfg.train_autoencoder.steps`` in legs that end at each count of ``snapshots``
    (``{step: model file}``, every step below the total), writing the model at that step after its leg.

    Resumes from ``checkpoint_path`` like :func:`train_autoencoder`; a count the checkpoint has already
    passed must have its model file already (else :class:`DataError`: it cannot be recovered).  Returns
    each leg's training summary (its ``history`` removed but for the last leg's)."""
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
    summary = train_autoencoder(cfg, variant, scenes, model_path, checkpoint_path)
    legs.append(summary)
    return legs


def read_length_results(runs: Path, steps: Sequence[int], seed: int, tags: Sequence[str]) -> dict[int, dict[str, Any]]:
    """``{steps: {tag: row}}`` of every lane (rows as :func:`rnr.evaluation.seed_study.read_results`); each
    lane's params must hold ``seed`` and its step count."""
    out: dict[int, dict[str, Any]] = {}
    for k in sorted(steps):
        lane = lane_for_steps(runs, k)
        record = lane / "seed_study_lane.json"
        held = json.loads(record.read_text())["overrides"].get("train_autoencoder.steps") if record.is_file() else None
        if held is None or int(held) != int(k):
            raise ValueError(f"{lane}: not a lane of train_autoencoder.steps={k} (its record says {held})")
        out[k] = read_results({seed: lane}, list(tags))[seed]
    return out


def summarise_lengths(results: dict[int, dict[str, Any]]) -> dict[str, Any]:
    """Per step count each variant's figures and its Full PSNR minus RNR-Map's at the same count."""
    rows = {}
    for k, by_tag in sorted(results.items()):
        tags = [t for t in VARIANT_ORDER if t in by_tag]
        vs = ({t: by_tag[t]["full_psnr"] - by_tag[BASELINE]["full_psnr"] for t in tags if t != BASELINE}
              if BASELINE in by_tag else {})
        rows[str(k)] = {"variants": {t: by_tag[t] for t in tags}, "full_psnr_vs_rnr_map": vs}
    return {"steps": sorted(results), "by_steps": rows}


def length_markdown(summary: dict[str, Any], seed: int) -> str:
    """One table: per step count and variant Full / Seen PSNR, map gain, and Full PSNR minus RNR-Map's."""
    lines = [f"Table I against training length (seed {seed}; every count from one training run per variant, "
             "the shorter counts its checkpoints; the same test frames throughout).", "",
             "| steps | variant | Full PSNR [dB] | Seen PSNR [dB] | Full SSIM | map gain [dB] "
             "| Full PSNR − RNR-Map's [dB] | paper Full PSNR |",
             "|--:|---|--:|--:|--:|--:|--:|--:|"]
    for k in summary["steps"]:
        row = summary["by_steps"][str(k)]
        for tag, v in row["variants"].items():
            diff = row["full_psnr_vs_rnr_map"].get(tag)
            lines.append(f"| {k} | {VARIANT_LABELS[tag]} | {v['full_psnr']:.2f} | {v['seen_psnr']:.2f} "
                         f"| {v['full_ssim']:.3f} | {v['map_gain_db']:+.2f} | "
                         f"{'—' if diff is None else f'{diff:+.2f}'} | {PAPER_TABLE_I[tag]['full'][0]:.2f} |")
    return "\n".join(lines) + "\n"


def training_history(checkpoint_path: Path) -> list[dict[str, float]]:
    """The per-step training history a checkpoint holds (loss, batch PSNR, ...)."""
    try:
        blob = torch.load(checkpoint_path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise FileNotFoundError(f"{checkpoint_path}: missing; run the longest lane first") from None
    return list(blob["history"])


def plot_training_length(summary: dict[str, Any], histories: dict[str, list[dict[str, float]]], path: Path) -> None:
    """Three panels: test Full (solid) and Seen (dashed) PSNR against the step count per variant, and the
    training loss and batch PSNR (moving averages over 50 steps) of each variant's run."""
    import numpy as np

    from rnr.reporting.figures import VARIANT_COLOURS, plt, save_figure

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    steps = summary["steps"]
    tags = [t for t in VARIANT_ORDER if all(t in summary["by_steps"][str(k)]["variants"] for k in steps)]
    for tag in tags:
        rows = [summary["by_steps"][str(k)]["variants"][tag] for k in steps]
        colour = VARIANT_COLOURS[tag]
        axes[0].plot(steps, [r["full_psnr"] for r in rows], "o-", color=colour, label=f"{VARIANT_LABELS[tag]}")
        axes[0].plot(steps, [r["seen_psnr"] for r in rows], "o--", color=colour, alpha=0.6)
        history = histories.get(tag, [])
        if history:
            x = np.array([h["step"] for h in history])
            for ax, key in ((axes[1], "loss"), (axes[2], "psnr")):
                y = np.array([h[key] for h in history])
                window = min(50, len(y))
                ax.plot(x[window - 1:], np.convolve(y, np.ones(window) / window, mode="valid"), color=colour,
                        label=VARIANT_LABELS[tag])
    axes[0].set(xlabel="training steps", ylabel="test PSNR [dB]", title="Full (solid) and Seen (dashed), test scenes")
    axes[1].set(xlabel="step", ylabel="loss (L1 rgb + L1 depth)", title="training loss (50-step mean)")
    axes[2].set(xlabel="step", ylabel="batch PSNR [dB]", title="training batch PSNR (50-step mean)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    save_figure(fig, path)


def model_state_equal(a: Path, b: Path) -> bool:
    """Whether two model files hold the same tensors, bit for bit."""
    sa = torch.load(a, map_location="cpu", weights_only=True)["state"]
    sb = torch.load(b, map_location="cpu", weights_only=True)["state"]
    return sa.keys() == sb.keys() and all(torch.equal(sa[n], sb[n]) for n in sa)
