"""The diagnostics' picture: per example frame, the ground truth, the frame's mean colour, the diagnostic's colour
image, and the sensor depth beside the diagnostic's depth (when it renders one)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rnr.reporting.figures import save_figure  # noqa: E402

DEPTH_RANGE_M = 6.0


def example_grid(rows: list[dict], path: Path, title: str) -> None:
    """``rows``: dicts with ``label``, ``gt`` and ``flat`` (uint8 [H, W, 3]), ``pred`` (uint8 [H, W, 3]),
    ``sensor_depth``, optional ``pred_depth`` (metres [H, W]) and optional ``surface`` (uint8 [H, W, 3], the
    field's colour at the sensor's points) -> one figure row each."""
    keys = ["gt", "flat", "pred", "surface", "sensor_depth", "pred_depth"]
    names = ["ground truth", "mean colour (oracle)", "diagnostic", "field colour at the sensor's points",
             "sensor depth", "rendered depth"]
    always = ("gt", "flat", "pred", "sensor_depth")
    shown = [k for k in keys if k in always or any(row.get(k) is not None for row in rows)]
    columns = [names[keys.index(k)] for k in shown]
    fig, axes = plt.subplots(len(rows), len(columns), figsize=(2.6 * len(columns), 2.1 * len(rows)), squeeze=False)
    for r, row in enumerate(rows):
        images = [row.get(k) for k in shown]
        for c, image in enumerate(images):
            ax = axes[r, c]
            ax.axis("off")
            if image is None:
                continue
            if image.ndim == 2:
                ax.imshow(np.where(image > 0, image, np.nan), vmin=0.0, vmax=DEPTH_RANGE_M, cmap="turbo")
            else:
                ax.imshow(image)
            if r == 0:
                ax.set_title(columns[c], fontsize=9)
        axes[r, 0].text(-0.05, 0.5, row["label"], transform=axes[r, 0].transAxes, ha="right", va="center",
                        fontsize=8, rotation=90)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
