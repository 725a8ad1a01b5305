"""Figures of Table II: error CDFs, particle-filter trajectories over the maps, heatmaps beside their queries."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rnr.reporting.figures import plt, save_figure

METHOD_COLOURS = {"rnr_map": "#7f7f7f", "rnr_map_pf": "#1f77b4", "rnr_map_pp": "#ff7f0e",
                  "rnr_map_pp_pf": "#d62728", "loc_nerf": "#2ca02c", "rnr_map_optim": "#9467bd",
                  "map_centre": "#17becf"}


def plot_error_cdfs(errors: dict[str, list[float]], threshold: float, path: Path) -> None:
    """Cumulative share of frames against the distance error (m), one line per method label; the title gives the
    frames per line (the stage passes every method's errors on the frames all of them ran on)."""
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    colours = list(METHOD_COLOURS.values())
    for k, (label, e) in enumerate(errors.items()):
        e = np.sort(np.asarray(e, dtype=np.float64))
        if len(e):
            ax.step(e, np.arange(1, len(e) + 1) / len(e), where="post", label=label, color=colours[k % len(colours)])
    ax.axvline(threshold, color="k", ls=":", lw=1, label=f"RR threshold {threshold} m")
    ax.set_xscale("log")
    ax.set_xlabel("distance error e_dist [m]")
    ax.set_ylabel("share of frames")
    ax.set_ylim(0, 1.01)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="lower right")
    counts = sorted({len(e) for e in errors.values()})
    frames = f"{counts[0]} frames each" if len(counts) == 1 else "frames per line: " + ", ".join(map(str, counts))
    ax.set_title(f"Localization error CDF (test scenes; {frames})", fontsize=10)
    save_figure(fig, path)


def _extent(origin_xy, cell_size: float, shape) -> list[float]:
    x0, y0 = origin_xy
    return [x0, x0 + shape[0] * cell_size, y0, y0 + shape[1] * cell_size]


def plot_trajectories(tracks: dict[str, dict[str, np.ndarray]], backgrounds: dict[str, tuple], methods: tuple[str, ...],
                      labels: dict[str, str], path: Path, max_scenes: int = 6,
                      title: str = "Particle-filter tracks over the maps (grey: observed cells)") -> None:
    """Small multiples, one per scene: the map's observed cells (grey), the true camera track (black) and
    the estimates of ``methods`` (``tracks["<scene>/<method>"]`` with ``estimate`` / ``truth`` [T, 3])."""
    names = list(backgrounds)[:max_scenes]
    cols = min(3, len(names))
    rows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names, strict=False):
        observed, origin, cell = backgrounds[name]
        ext = _extent(origin, cell, observed.shape)
        ax.imshow(observed.T, origin="lower", extent=ext, cmap="Greys", vmin=0, vmax=3, interpolation="nearest")
        truth = tracks[f"{name}/{methods[0]}"]["truth"]
        ax.plot(truth[:, 0], truth[:, 1], "k.-", lw=1.2, ms=3, label="ground truth")
        for m in methods:
            est = tracks[f"{name}/{m}"]["estimate"]
            ax.plot(est[:, 0], est[:, 1], ".-", lw=0.9, ms=3, color=METHOD_COLOURS.get(m), label=labels.get(m, m))
        pad = 1.0
        xy = np.concatenate([truth[:, :2]] + [tracks[f"{name}/{m}"]["estimate"][:, :2] for m in methods])
        xy = xy[np.isfinite(xy).all(1)]
        ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
        ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
        ax.set_aspect("equal")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)


def plot_heatmaps(examples: list[dict], path: Path) -> None:
    """Each query image beside its heatmap (probability summed over the rotations, log scale) with the
    true position (white cross) and the argmax (red dot)."""
    if not examples:
        return
    fig, axes = plt.subplots(len(examples), 2, figsize=(8, 3.2 * len(examples)), squeeze=False)
    for row, ex in zip(axes, examples, strict=True):
        row[0].imshow(ex["rgb"])
        row[0].set_title(f"query ({ex['scene']})", fontsize=9)
        row[0].axis("off")
        hm = ex["heatmap"]
        p = np.exp(hm.log_prob.double().numpy()).sum(0)
        ext = _extent(hm.origin_xy, hm.cell_size, p.shape)
        img = row[1].imshow(np.log10(np.maximum(p, 1e-8)).T, origin="lower", extent=ext, cmap="magma", vmin=-8, vmax=0)
        best = hm.argmax()
        t = ex["truth"]
        row[1].plot(t[0], t[1], "wx", ms=9, mew=2, label="truth")
        row[1].plot(best[0], best[1], "o", color="#d62728", ms=5, label="argmax")
        obs = p > 1e-8
        if obs.any():
            us, vs = np.nonzero(obs)
            x0, y0 = hm.origin_xy
            row[1].set_xlim(x0 + (us.min() - 2) * hm.cell_size, x0 + (us.max() + 3) * hm.cell_size)
            row[1].set_ylim(y0 + (vs.min() - 2) * hm.cell_size, y0 + (vs.max() + 3) * hm.cell_size)
        row[1].set_title("heatmap log10 p(x, y) (summed over yaw)", fontsize=9)
        row[1].legend(fontsize=7, loc="upper right")
        fig.colorbar(img, ax=row[1], fraction=0.046)
    save_figure(fig, path)
