"""Figures of the robot side: tracks drawn on occupancy maps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rnr.config import Config
from rnr.navigation.occupancy import OccupancyMap, safe_clearance, safe_radius
from rnr.reporting.figures import plt, save_figure


def occupancy_image(occ: OccupancyMap, cfg: Config) -> tuple[np.ndarray, list[float]]:
    """RGB image (y up, for imshow origin='lower') of the map with its safe region, and its extent."""
    img = occ.to_rgb(safe_clearance(occ, cfg.navigation) > safe_radius(cfg.navigation))
    x0, y0, x1, y1 = occ.bounds
    return img, [x0, x1, y0, y1]


TRACK_COLOURS = ("#d62728", "#1f77b4", "#2ca02c")


def plot_replay(panels: list[tuple[str, OccupancyMap, dict[str, list]]], cfg: Config, path: Path) -> None:
    """One panel per environment: the occupancy map, the true drive and each replayed track's estimates
    (``{label: frame records}``, all of the same frames)."""
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 5), squeeze=False)
    for ax, (kind, occ, tracks) in zip(axes[0], panels, strict=True):
        img, ext = occupancy_image(occ, cfg)
        ax.imshow(img, extent=ext, origin="upper")
        truth = np.stack([r.truth for r in next(iter(tracks.values()))])
        ax.plot(truth[:, 0], truth[:, 1], "k.-", lw=1, ms=3, label="reference (recorded poses)")
        for (label, records), colour in zip(tracks.items(), TRACK_COLOURS, strict=False):
            est = np.stack([r.estimate for r in records])
            ax.plot(est[:, 0], est[:, 1], ".-", color=colour, lw=1, ms=3, alpha=0.8, label=f"{label} (replayed)")
        ax.set_title(f"{kind}: replayed drive", fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="best")
    save_figure(fig, path)
