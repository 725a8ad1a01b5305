"""The benchmark's figures: component medians (bars) and the scaling curves (log-log with fits)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rnr.bench.scaling import area_log_area
from rnr.reporting.figures import VARIANT_COLOURS, plt, save_figure

GROUPS = (("data", ("synthetic_render", "resize_frame"), "#7f7f7f"),
          ("mapping", ("f_reg", "mapping_"), "#1f77b4"),
          ("rendering", ("render_image",), "#ff7f0e"),
          ("localization", ("loc_", "pf_update", "localization_"), VARIANT_COLOURS["true_true"]),
          ("baselines", ("loc_nerf_step", "optim_step"), "#9467bd"),
          ("navigation", ("nav_",), "#2ca02c"))


def group_of(name: str) -> tuple[str, str]:
    """(group, colour) of a component name (the first matching prefix; baselines before localization)."""
    for label, prefixes, colour in sorted(GROUPS, key=lambda g: g[0] != "baselines"):
        if any(name.startswith(p) for p in prefixes):
            return label, colour
    return "other", "#bcbd22"


def plot_components(components: dict[str, Any], path: Path, title: str) -> None:
    """Horizontal bars of each component's median (log scale) with p10-p90 whiskers."""
    names = list(components)
    med = np.array([components[n]["median_ms"] for n in names], np.float64)
    lo = med - np.array([components[n]["p10_ms"] for n in names], np.float64)
    hi = np.array([components[n]["p90_ms"] for n in names], np.float64) - med
    colours = [group_of(n)[1] for n in names]
    fig, ax = plt.subplots(figsize=(8, 0.32 * len(names) + 1.2))
    y = np.arange(len(names))[::-1]
    ax.barh(y, med, color=colours, xerr=np.vstack([lo, hi]), error_kw={"lw": 0.8, "capsize": 2})
    ax.set_yticks(y, names, fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("median wall time per call [ms] (whiskers: p10-p90)")
    for yi, m in zip(y, med, strict=True):
        ax.text(m * 1.15, yi, f"{m:.3g}", va="center", fontsize=7)
    seen = {}
    for n in names:
        label, colour = group_of(n)
        seen.setdefault(label, colour)
    ax.legend(handles=[plt.Rectangle((0, 0), 1, 1, color=c) for c in seen.values()], labels=list(seen),
              fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ax.grid(axis="x", alpha=0.3, which="both")
    ax.set_title(title, fontsize=9)
    save_figure(fig, path)


def _ticks(ax: Any, x: np.ndarray) -> None:
    """Log x axis with the measured points as its (plain-number) ticks."""
    ax.set_xscale("log")
    ax.set_xticks(x, [f"{v:g}" for v in x])
    ax.minorticks_off()


def _reference(ax: Any, x: np.ndarray, ref: np.ndarray, t: np.ndarray, label: str | None) -> None:
    """A reference curve ``ref`` scaled to pass through the last measured point."""
    ax.plot(x, ref * (t[-1] / ref[-1]), ls="--", color="#555555", lw=1, label=label)


def plot_scaling(scaling: dict[str, Any], path: Path, title: str) -> None:
    """Four log-log panels: heatmap and key map vs map side (with U^2 log U^2), heatmap vs rotations,
    filter update vs particles, mapping vs frames (with the fitted exponents)."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5), layout="constrained")
    red = VARIANT_COLOURS["true_true"]
    ms = scaling["map_size"]
    sides = np.asarray(ms["sides"], np.float64)
    ax = axes[0, 0]
    for key, colour, label in (("heatmap_ms", red, "heatmap per step"), ("key_map_ms", "#1f77b4", "key map (once)")):
        t = np.asarray(ms[key], np.float64)
        summary = ms.get(key.replace("_ms", ""), {})
        fit = f" (t ~ A^{summary['fit_vs_area']['exponent']:.2f})" if summary else ""
        ax.plot(sides, t, "o-", color=colour, label=label + fit)
        _ticks(ax, sides)
        if len(sides) > 1:
            _reference(ax, sides, area_log_area(sides), t, "A log A through the last point" if key == "heatmap_ms"
                       else None)
    ax.set_xlabel(f"map side U [cells] (fully observed, R = {ms['rotations']})")
    ax.set_ylabel("ms")
    rot_label = f"rotations R (U = {scaling['rotations']['map_size']})"
    panels = ((axes[0, 1], "rotations", "rotations", "heatmap_ms", rot_label, "heatmap per step"),
              (axes[1, 0], "particles", "particles", "update_ms", "particles", "filter predict + update"),
              (axes[1, 1], "frames", "frames", "mapping_ms", "frames registered", "whole map"))
    for ax, key, xkey, ykey, xlabel, label in panels:
        x = np.asarray(scaling[key][xkey], np.float64)
        t = np.asarray(scaling[key][ykey], np.float64)
        fit = scaling[key].get("fit") or {}
        ax.plot(x, t, "o-", color=red, label=label + (f" (t ~ x^{fit['exponent']:.2f})" if fit else ""))
        _ticks(ax, x)
        if len(x) > 1:
            _reference(ax, x, x, t, "linear through the last point")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("ms")
    for ax in axes.flat:
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
