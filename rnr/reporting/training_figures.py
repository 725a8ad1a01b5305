"""Figures of the training stages that are not in :mod:`rnr.reporting.figures`: the localizer's loss and
top-1 accuracy curves (``reports/figures/loss_localizer_<method>.png``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rnr.reporting.figures import plt, save_figure


def plot_localizer_curves(history: list[dict[str, float]], path: Path, title: str) -> None:
    """Loss and top-1 accuracy within 1 m (per batch, and on the held-out queries where validated) against the step."""
    steps = np.array([h["step"] for h in history])
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    for ax, key, label in ((axes[0], "loss", "cross-entropy"), (axes[1], "top1_1m", "batch top-1 within 1 m")):
        values = np.array([h[key] for h in history], dtype=np.float64)
        window = max(1, len(values) // 25)
        ax.plot(steps, values, color="#bbbbbb", lw=0.8, label="per step")
        if len(values) >= window > 1:
            smooth = np.convolve(values, np.ones(window) / window, mode="valid")
            ax.plot(steps[window - 1:], smooth, color="#d62728", lw=1.8, label=f"mean of {window}")
        if key == "top1_1m":
            val = [(h["step"], h["heldout_top1_1m"]) for h in history if "heldout_top1_1m" in h]
            if val:
                ax.plot(*zip(*val, strict=True), "o-", color="#1f77b4", lw=1.4, ms=4, label="held-out queries")
        ax.set_xlabel("step")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
