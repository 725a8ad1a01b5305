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


def plot_replay(panels: list[tuple[str, OccupancyMap, list]], cfg: Config, path: Path) -> None:
    """One panel per environment: the occupancy map, the true drive and the filter's estimates."""
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 5), squeeze=False)
    for ax, (kind, occ, records) in zip(axes[0], panels, strict=True):
        img, ext = occupancy_image(occ, cfg)
        ax.imshow(img, extent=ext, origin="upper")
        truth = np.stack([r.truth for r in records])
        est = np.stack([r.estimate for r in records])
        ax.plot(truth[:, 0], truth[:, 1], "k.-", lw=1, ms=3, label="reference (recorded poses)")
        ax.plot(est[:, 0], est[:, 1], ".-", color="#d62728", lw=1, ms=3, label="RNR-Map++ w/ PF (replayed)")
        ax.set_title(f"{kind}: replayed drive", fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="best")
    save_figure(fig, path)
