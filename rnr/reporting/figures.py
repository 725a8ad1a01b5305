"""Figures of the pipeline (matplotlib, Agg backend, PNG written atomically)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rnr.io.atomic import atomic_write_bytes  # noqa: E402

VARIANT_COLOURS = {"false_false": "#7f7f7f", "true_false": "#1f77b4", "false_true": "#ff7f0e", "true_true": "#d62728"}


def save_figure(fig: plt.Figure, path: Path) -> None:
    """Write ``fig`` as PNG to ``path`` atomically and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    if len(values) < window or window < 2:
        return values
    kernel = np.ones(window) / window
    return np.convolve(values, kernel, mode="valid")


def plot_loss_curve(history: list[dict[str, float]], path: Path, title: str) -> None:
    """Training loss and batch PSNR against the step (raw and a moving average), the weight head's
    logit spread (a flat 0 there means beta stayed uniform) and the latents' within-cell height R²
    when the history has them."""
    steps = np.array([h["step"] for h in history])
    panels = [("loss", "loss (L1 rgb + w L1 depth)"), ("psnr", "batch PSNR [dB]")]
    if history and "logit_std" in history[0]:
        panels.append(("logit_std", "weight logit std over valid pixels"))
    if history and "height_r2_cell" in history[0]:
        panels.append(("height_r2_cell", "latent variance within cells explained by height (R²)"))
    if history and "colour_r2" in history[0]:
        panels.append(("colour_r2", "context colour explained linearly by latents (R²)"))
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 3.4))
    for ax, (key, label) in zip(axes, panels, strict=True):
        values = np.array([h[key] for h in history])
        window = max(1, len(values) // 25)
        ax.plot(steps, values, color="#bbbbbb", lw=0.8, label="per step")
        smooth = _smooth(values, window)
        ax.plot(steps[window - 1:][: len(smooth)], smooth, color="#d62728", lw=1.8, label=f"mean of {window}")
        ax.set_xlabel("step")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)


def plot_message(text: str, path: Path, title: str = "") -> None:
    """A figure that only says ``text`` (a stage's figure when there is nothing to draw, e.g. a skipped scene)."""
    fig, ax = plt.subplots(figsize=(6, 1.6))
    ax.text(0.5, 0.5, text, ha="center", va="center", wrap=True, fontsize=9)
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=10)
    save_figure(fig, path)
