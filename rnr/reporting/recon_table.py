"""Table I (reconstruction quality of the Weight x PE grid) and its figures.

Inputs are the ``eval_recon`` metrics of the four variants; outputs are ``recon.md`` /
``recon.tex`` in the paper's layout (ours beside the paper's ScanNet numbers) and the flat
metrics ``recon.<weight>_<pe>.<seen|full>.<psnr|ssim|lpips>``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rnr.reporting.figures import plt, save_figure

VARIANT_ORDER = ("false_false", "true_false", "false_true", "true_true")  # the paper's row order
VARIANT_LABELS = {"false_false": "RNR-Map (no weight, no PE)", "true_false": "weight only", "false_true": "PE only",
                  "true_true": "RNR-Map++ (weight + PE)"}
METRICS = ("psnr", "ssim", "lpips")
# Table I of the paper (ScanNet test scenes): (seen, full) x (psnr, ssim, lpips)
PAPER_TABLE_I = {
    "false_false": {"seen": (16.318, 0.465, 0.613), "full": (16.315, 0.466, 0.613)},
    "true_false": {"seen": (16.351, 0.468, 0.611), "full": (16.607, 0.470, 0.610)},
    "false_true": {"seen": (18.972, 0.566, 0.536), "full": (18.965, 0.566, 0.536)},
    "true_true": {"seen": (19.113, 0.571, 0.533), "full": (19.106, 0.571, 0.532)},
}


BASELINE_METRICS = ("psnr_over_oracle", "depth_abs_m", "depth_abs_rel")
"""Per variant and set, against the trivial baseline and the sensor (:func:`rnr.evaluation.recon.evaluate_scene`)."""


def _rounded(value: float | None) -> float | None:
    return None if value is None or math.isnan(value) else round(value, 4)


def recon_metrics(results: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """``{"recon": {tag: {seen|full: {psnr, ssim, lpips, psnr_over_oracle, depth_abs_m, depth_abs_rel}},
    "oracle": {seen|full: {psnr, ssim, frames}}}}``: LPIPS is None where it was not computed; ``oracle`` is each
    frame painted with its own mean colour, on the same frames as every variant (results from before the oracle
    existed have no ``oracle`` and no baseline keys)."""
    out: dict[str, Any] = {}
    for tag in VARIANT_ORDER:
        r = results[tag]
        out[tag] = {s: {m: (round(r[s][m], 4) if m in r[s] else None) for m in METRICS} for s in ("seen", "full")}
        for s in ("seen", "full"):
            out[tag][s].update({m: _rounded(r[s][m]) for m in BASELINE_METRICS if m in r[s]})
        out[tag]["full"]["map_gain_db"] = round(r["full"]["map_gain_db"], 4)
        out[tag]["observed_cells_median"] = r.get("observed_cells_median")
        for key in ("logit_std", "logit_saturated"):
            if r.get(key) is not None:
                out[tag][key] = round(r[key], 4)
    first = results[VARIANT_ORDER[0]]
    if all("oracle_psnr" in first[s] for s in ("seen", "full")):
        out["oracle"] = {s: {"psnr": round(first[s]["oracle_psnr"], 4), "ssim": round(first[s]["oracle_ssim"], 4),
                             "frames": first[s]["frames"]} for s in ("seen", "full")}
        if "stride" in first["full"]:
            out["oracle"]["full"]["stride"] = int(first["full"]["stride"])  # eval_recon averages it over scenes
    return {"recon": out}


def baseline_markdown(metrics: dict[str, Any], scenes: str = "each test scene") -> str:
    """Table I against a trivial baseline and the sensor: each variant's PSNR minus that of each frame painted
    with its own mean colour (same frames), and its rendered depth's error against the sensor depth ('' when the
    metrics predate these measures); ``scenes`` names where the Full frames come from."""
    r = metrics["recon"]
    if "oracle" not in r:
        return ""
    rows = ["| variant | Seen PSNR − oracle [dB] | Full PSNR − oracle [dB] | Seen depth error [m] | "
            "Full depth error [m] | Full depth error (relative) |", "|---|--:|--:|--:|--:|--:|"]
    for tag in VARIANT_ORDER:
        v = r[tag]
        rows.append(f"| {VARIANT_LABELS[tag]} | {_signed(v['seen'].get('psnr_over_oracle'))} | "
                    f"{_signed(v['full'].get('psnr_over_oracle'))} | {_fmt(v['seen'].get('depth_abs_m'), 3)} | "
                    f"{_fmt(v['full'].get('depth_abs_m'), 3)} | {_fmt(v['full'].get('depth_abs_rel'), 3)} |")
    o = r["oracle"]
    full_stride = o["full"].get("stride")
    stride = (f"every {ordinal(full_stride)} frame of {scenes}" if full_stride and full_stride > 1
              else "every frame" if full_stride == 1 else "the eval_recon.full_stride-th frames")
    note = (f"Oracle: each frame painted with its own mean colour (it knows the frame's average), on exactly the "
            f"frames of each row: Seen PSNR {o['seen']['psnr']:.2f} dB / SSIM {o['seen']['ssim']:.3f} over "
            f"{o['seen']['frames']} frames, Full PSNR {o['full']['psnr']:.2f} dB / SSIM {o['full']['ssim']:.3f} over "
            f"{o['full']['frames']} frames ({stride}; the paper's Full set is every frame). Depth error: mean "
            f"absolute difference of the rendered z-depth to the sensor's over its valid pixels.")
    return "\n".join(rows) + "\n\n" + note + "\n"


def ordinal(n: int) -> str:
    """``2`` -> ``2nd``, ``11`` -> ``11th``, ``23`` -> ``23rd``."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _signed(value: float | None, digits: int = 2) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:+.{digits}f}"


def map_contribution_markdown(metrics: dict[str, Any]) -> str:
    """How much each variant's renders owe to its map (Full PSNR minus that of an all-zero map), and
    whether its weight head discriminates at all (logit std 0, or every logit at the bound, is a
    head that leaves beta uniform or a hard mask and passes no gradient)."""
    rows = ["| variant | Full PSNR − PSNR with all-zero latents [dB] | observed cells per test map (median) "
            "| weight logits: std / share at the bound |",
            "|---|--:|--:|--:|"]
    for tag in VARIANT_ORDER:
        r = metrics["recon"][tag]
        cells = r.get("observed_cells_median")
        cells_text = "n/a" if cells is None else str(cells)
        if "logit_std" in r:
            head = f"{r['logit_std']:.2f} / {r['logit_saturated']:.0%}"
        else:
            head = "n/a" if tag.startswith("true") else "— (no weights)"
        rows.append(f"| {VARIANT_LABELS[tag]} | {r['full']['map_gain_db']:+.2f} | {cells_text} | {head} |")
    return "\n".join(rows) + "\n"


def _fmt(value: float | None, digits: int) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def _flags(tag: str) -> tuple[bool, bool]:
    weight, pe = tag.split("_")
    return weight == "true", pe == "true"


def table_markdown(metrics: dict[str, Any], lpips_reason: str = "", paper: bool = True) -> str:
    """Table I in Markdown: each cell 'ours (paper)', or ours alone without ``paper`` (a real scene's rows)."""
    rows = ["| Weight | PE | Seen PSNR ↑ | Seen SSIM ↑ | Seen LPIPS ↓ | Full PSNR ↑ | Full SSIM ↑ | Full LPIPS ↓ |",
            "|:-:|:-:|--:|--:|--:|--:|--:|--:|"]
    for tag in VARIANT_ORDER:
        weight, pe = _flags(tag)
        cells = []
        for s in ("seen", "full"):
            for m, theirs, digits in zip(METRICS, PAPER_TABLE_I[tag][s], (2, 3, 3), strict=True):
                ours = _fmt(metrics['recon'][tag][s][m], digits)
                cells.append(f"{ours} ({theirs:.{digits}f})" if paper else ours)
        rows.append(f"| {'✓' if weight else '✗'} | {'✓' if pe else '✗'} | " + " | ".join(cells) + " |")
    note = "Each cell: ours (the paper's, ScanNet test scenes)." if paper else ""
    if lpips_reason:
        note += f" LPIPS n/a: {lpips_reason}."
    return "\n".join(rows) + "\n\n" + (note.strip() + "\n" if note else "")


def table_latex(metrics: dict[str, Any]) -> str:
    """Table I as a LaTeX tabular in the paper's layout (needs booktabs, \\checkmark, \\xmark)."""
    best = {(s, m): (max if m != "lpips" else min)(
        (metrics["recon"][t][s][m] for t in VARIANT_ORDER if metrics["recon"][t][s][m] is not None), default=None)
        for s in ("seen", "full") for m in METRICS}
    lines = [r"\begin{tabular}{cc|cccccc}", r"\toprule",
             r"\multicolumn{2}{c|}{} & \multicolumn{3}{c}{\textbf{Seen}} & \multicolumn{3}{c}{\textbf{Full}} \\",
             r"\cmidrule(lr){3-5}\cmidrule(lr){6-8}",
             r"Weight & PE & PSNR $\uparrow$ & SSIM $\uparrow$ & LPIPS $\downarrow$ "
             r"& PSNR $\uparrow$ & SSIM $\uparrow$ & LPIPS $\downarrow$ \\", r"\midrule"]
    for tag in VARIANT_ORDER:
        weight, pe = _flags(tag)
        if tag == "true_true":
            lines.append(r"\midrule")
        cells = []
        for s in ("seen", "full"):
            for m in METRICS:
                v = metrics["recon"][tag][s][m]
                text = _fmt(v, 3)
                cells.append(rf"\textbf{{{text}}}" if v is not None and v == best[(s, m)] else text)
        flag = lambda b: r"\checkmark" if b else r"\xmark"  # noqa: E731
        lines.append(f"{flag(weight)} & {flag(pe)} & " + " & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def plot_recon_samples(samples: dict[str, dict[str, np.ndarray]], path, titles: dict[str, str],
                       suptitle: str = "Renders from the test maps (first test scene)") -> None:
    """The paper's Fig. 4 and more, one row per frame: ground truth, the oracle (the frame painted with its mean
    colour) and each variant's render; then the sensor's depth beside each variant's rendered depth (one colour
    scale per row, grey: no sensor depth).  ``samples[tag]``: :func:`rnr.evaluation.recon.sample_renders`'s
    arrays; samples written before the depth and the oracle existed (``frames``, ``gt``, ``pred`` only) give the
    colour columns alone."""
    tags = list(samples)
    first = samples[tags[0]]
    with_oracle = "oracle" in first
    with_depth = "gt_depth" in first and all("depth" in samples[t] for t in tags)
    columns = [("ground truth", lambda row: first["gt"][row], None)]
    if with_oracle:
        columns.append(("oracle: mean colour", lambda row: first["oracle"][row], None))
    columns += [(titles[t], lambda row, t=t: samples[t]["pred"][row], None) for t in tags]
    if with_depth:
        columns.append(("sensor depth", lambda row: _sensor_depth_m(first["gt_depth"][row]), "depth"))
        columns += [(f"depth, {titles[t].split(' (')[0]}", lambda row, t=t: samples[t]["depth"][row], "depth")
                    for t in tags]
    n = len(first["frames"])
    fig, axes = plt.subplots(n, len(columns), figsize=(2.4 * len(columns), 2.0 * n), squeeze=False)
    cmap = plt.get_cmap("viridis").with_extremes(bad="#bbbbbb")
    for row in range(n):
        far = float(first["gt_depth"][row].max()) / 1000.0 if with_depth else 0.0
        for col, (_, image, kind) in enumerate(columns):
            if kind == "depth":
                axes[row, col].imshow(image(row), cmap=cmap, vmin=0.0, vmax=far if far > 0 else 1.0)
            else:
                axes[row, col].imshow(image(row))
        axes[row, 0].set_ylabel(f"frame {int(first['frames'][row])}", fontsize=8)
    for col, (title, _, _) in enumerate(columns):
        axes[0, col].set_title(title, fontsize=8)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(suptitle + (" (depth: 0 m to each row's farthest sensor depth)" if with_depth else ""), fontsize=10)
    save_figure(fig, path)


def _sensor_depth_m(depth_mm: np.ndarray) -> np.ndarray:
    """uint16 mm [H, W] -> float metres, NaN where the sensor has no depth (0)."""
    out = depth_mm.astype(np.float64) / 1000.0
    out[depth_mm == 0] = np.nan
    return out


def relative_log_weights(beta: np.ndarray) -> np.ndarray:
    """log10 of beta [H, W] relative to uniform over the pixels it weighs (0 = uniform; NaN where beta is 0)."""
    weighed = beta > 0
    out = np.full(beta.shape, np.nan)
    out[weighed] = np.log10(beta[weighed] * weighed.sum())
    return out


def plot_weight_maps(images: np.ndarray, betas: np.ndarray, path, span: float = 2.0) -> None:
    """Images beside their pixel weights beta (the paper's Fig. 3); ``betas`` [N, H, W].

    beta is drawn as log10 relative to uniform on one shared scale of +-``span`` decades, so a
    uniform head (every logit at the same value) is one flat colour and a hard mask shows as two;
    pixels that are not registered are grey."""
    n = len(images)
    fig, axes = plt.subplots(2, n, figsize=(2.6 * n, 4.2), squeeze=False)
    cmap = plt.get_cmap("coolwarm").with_extremes(bad="#bbbbbb")
    for k in range(n):
        axes[0, k].imshow(images[k])
        im = axes[1, k].imshow(relative_log_weights(betas[k]), cmap=cmap, vmin=-span, vmax=span)
        for ax in axes[:, k]:
            ax.set_xticks([])
            ax.set_yticks([])
    axes[0, 0].set_ylabel("image", fontsize=9)
    axes[1, 0].set_ylabel("weight β", fontsize=9)
    fig.colorbar(im, ax=axes[1, :].tolist(), shrink=0.8, label="log10 β relative to uniform")
    fig.suptitle("Pixel weights of the RNR-Map++ encoder (0 = uniform; grey = not registered)", fontsize=10)
    save_figure(fig, path)
