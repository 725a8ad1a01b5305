"""Figures of Table III: every episode's track on the occupancy map, and goal images beside final views."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rnr.config import Config
from rnr.navigation.occupancy import OccupancyMap
from rnr.navigation.replay_figures import occupancy_image
from rnr.navigation.sim import SimRobot
from rnr.reporting.figures import plt, save_figure

OUTCOME_COLOURS = {"success": "#2ca02c", "collision": "#d62728", "stopped_far": "#ff7f0e", "step_limit": "#9467bd"}


def plot_episodes(results: dict[str, list], occupancies: dict[str, OccupancyMap], cfg: Config, path: Path) -> None:
    """Small multiples: one row per (method, environment), one panel per episode; the true track coloured
    by outcome, the estimates dashed, start (o) and goal (*) marked."""
    rows = [(m, env) for m in results for env in occupancies]
    cols = max(len([r for r in results[m] if r.env == env]) for m, env in rows)
    fig, axes = plt.subplots(len(rows), cols, figsize=(1.9 * cols, 2.1 * len(rows)), squeeze=False)
    for row, (method, env) in zip(axes, rows, strict=True):
        img, ext = occupancy_image(occupancies[env], cfg)
        episodes = [r for r in results[method] if r.env == env]
        for ax, r in zip(row, episodes, strict=False):
            ax.imshow(img, extent=ext, origin="upper")
            colour = OUTCOME_COLOURS.get(r.reason, "#7f7f7f")
            if len(r.truth):
                ax.plot(r.truth[:, 0], r.truth[:, 1], "-", color=colour, lw=1.2)
                est = r.estimates[np.isfinite(r.estimates).all(1)]
                ax.plot(est[:, 0], est[:, 1], "--", color="#1f77b4", lw=0.7)
                ax.plot(*r.truth[0, :2], "o", color="k", ms=3)
            ax.set_title(f"{r.start[:10]}→{r.goal[:10]}\n{r.reason}", fontsize=6, color=colour)
            ax.set_xticks([])
            ax.set_yticks([])
        for ax in row[len(episodes):]:
            ax.axis("off")
        row[0].set_ylabel(f"{method}\n{env}", fontsize=8)
    fig.suptitle("Navigation episodes (true track coloured by outcome; blue dashed: estimate)", fontsize=10)
    save_figure(fig, path)


def plot_goal_views(results: dict[str, list], scenes: dict, cfg: Config, path: Path, per_method: int = 4,
                    method: str | None = None) -> None:
    """For a few episodes of ``method`` (default: the first of ``results``), half of them successes where there
    are any: the goal image beside the view where the robot stopped."""
    method = method if method in results else next(iter(results))
    good = [r for r in results[method] if r.success]
    bad = [r for r in results[method] if not r.success]
    n_good = min(len(good), per_method // 2)
    chosen = (good[:: max(1, len(good) // max(n_good, 1))][:n_good]
              + bad[:: max(1, len(bad) // max(per_method - n_good, 1))][:per_method - n_good])
    if not chosen:
        return
    fig, axes = plt.subplots(len(chosen), 2, figsize=(6, 2.4 * len(chosen)), squeeze=False)
    for row, r in zip(axes, chosen, strict=True):
        robot = SimRobot(scenes[r.env], cfg.navigation, 0)
        goal_rgb, _ = robot.goal_image(r.goal)
        final_rgb, _ = robot.render(r.truth[-1]) if len(r.truth) else (np.zeros_like(goal_rgb), None)
        row[0].imshow(goal_rgb)
        row[0].set_title(f"{method} goal: {r.env} / {r.goal}", fontsize=8)
        row[1].imshow(final_rgb)
        row[1].set_title(f"stopped ({r.reason}, {r.final_error_m:.2f} m off)", fontsize=8)
        for ax in row:
            ax.axis("off")
    save_figure(fig, path)
