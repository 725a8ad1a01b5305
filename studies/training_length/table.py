"""Table I against training length: each step count's figures per variant, its Full PSNR minus RNR-Map's at
the same count, the Markdown table and the figure."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rnr.errors import DataError
from rnr.reporting.figures import VARIANT_COLOURS, plt, save_figure
from rnr.reporting.recon_table import PAPER_TABLE_I, VARIANT_LABELS, VARIANT_ORDER

BASELINE = "false_false"
"""Each variant's Full PSNR is compared with RNR-Map's (no weight, no PE) at the same step count."""


def eval_path(results: Path, steps: int, tag: str) -> Path:
    """The ``eval_recon`` result of one step count and variant under ``results``."""
    return Path(results) / f"eval_recon_{int(steps)}_{tag}.json"


def read_length_results(results: Path, steps: Sequence[int], tags: Sequence[str]) -> dict[int, dict[str, Any]]:
    """``{steps: {tag: {full_psnr, seen_psnr, full_ssim, seen_ssim, map_gain_db}}}`` from the ``eval_recon``
    results; each must say it evaluated that step count."""
    out: dict[int, dict[str, Any]] = {}
    for k in sorted(steps):
        out[k] = {}
        for tag in tags:
            path = eval_path(results, k, tag)
            try:
                r = json.loads(path.read_text())
            except FileNotFoundError:
                raise DataError(f"{path}: missing; run dvc repro studies/training_length/dvc.yaml") from None
            if r.get("steps") != k:
                raise DataError(f"{path}: the result of steps={r.get('steps')!r}, expected {k}")
            out[k][tag] = {"full_psnr": r["full"]["psnr"], "seen_psnr": r["seen"]["psnr"],
                           "full_ssim": r["full"]["ssim"], "seen_ssim": r["seen"]["ssim"],
                           "map_gain_db": r["full"]["map_gain_db"]}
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
    lines = [f"Table I against training length (train_seed {seed}; every count from one training run per variant, "
             "the shorter counts its snapshots; the same test frames throughout).", "",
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


def plot_training_length(summary: dict[str, Any], histories: dict[str, list[dict[str, float]]], path: Path) -> None:
    """Three panels: test Full (solid) and Seen (dashed) PSNR against the step count per variant, and the
    training loss and batch PSNR (moving averages over 50 steps) of each variant's run."""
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
