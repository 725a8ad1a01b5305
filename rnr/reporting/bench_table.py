"""Per-component timings (the paper's quoted run times) beside ours: checked metrics, Markdown and LaTeX."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rnr.errors import DataError
from rnr.reporting.inputs import fmt, hz, number, numeric_extras, section

TIMES = ("f_reg_ms", "localization_pf_ms", "loc_nerf_ms", "optim_ms")
RATIOS = ("loc_nerf_ratio", "optim_ratio")
LABELS = {
    "f_reg_ms": "F_reg (register one RGB-D frame into the map)",
    "localization_pf_ms": "RNR-Map++ localization w/ PF, per frame",
    "loc_nerf_ms": "Loc-NeRF, per frame",
    "optim_ms": "RNR-Map optimisation-based tracking, per frame",
    "loc_nerf_ratio": "Loc-NeRF time / ours (w/ PF)",
    "optim_ratio": "optimisation time / ours (w/ PF)",
}
# The paper's run times (i7-10875H + RTX 2070 Super): F_reg 12.1 ms (82.6 Hz), localization w/ PF
# 33.8 ms (29.6 Hz, ScanNet size), Loc-NeRF 2340 ms (0.43 Hz), optimisation 248 ms (4.03 Hz, Kinect
# size, against RNR-Nav's 39.4 ms there: "more than six times faster").
PAPER_BENCH: dict[str, float] = {
    "f_reg_ms": 12.1, "localization_pf_ms": 33.8, "loc_nerf_ms": 2340.0, "optim_ms": 248.0,
    "loc_nerf_ratio": 2340.0 / 33.8, "optim_ratio": 248.0 / 39.4,
}


def bench_metrics(data: Any, path: Path | str) -> tuple[dict[str, Any], str]:
    """Checked ``{f_reg_ms, ..., optim_ratio, extras...}`` and the device string ('' when not given)."""
    bench = section(data, "bench", path)
    out: dict[str, Any] = {k: number(bench, k, path, "bench", nullable=True, lo=0.0) for k in TIMES + RATIOS}
    out.update(numeric_extras(bench, set(TIMES + RATIOS)))
    device = bench.get("device", data.get("device", "") if isinstance(data, dict) else "")
    if not isinstance(device, str):
        raise DataError(f"{path}: `bench.device` must be a string, got {device!r}")
    return out, device


def bench_markdown(bench: dict[str, Any], device: str = "") -> str:
    """Timings in Markdown: ours (ms, Hz) beside the paper's, then the speed ratios."""
    rows = ["| what | ours (ms) | ours (Hz) | paper (ms) | paper (Hz) |", "|:--|--:|--:|--:|--:|"]
    for k in TIMES:
        rows.append(f"| {LABELS[k]} | {fmt(bench[k], 1)} | {fmt(hz(bench[k]), 2)} | {PAPER_BENCH[k]:.1f} | "
                    f"{hz(PAPER_BENCH[k]):.2f} |")
    rows += ["", "| ratio | ours | paper |", "|:--|--:|--:|"]
    for k in RATIOS:
        rows.append(f"| {LABELS[k]} | {fmt(bench[k], 1)}× | {PAPER_BENCH[k]:.1f}× |")
    where = f"Ours measured on: {device}. " if device else ""
    return ("\n".join(rows) + f"\n\n{where}The paper's: an Intel i7-10875H laptop with an RTX 2070 Super; its "
            "optimisation ratio is against RNR-Nav's 39.4 ms at the Kinect image size.\n")


def bench_latex(bench: dict[str, Any]) -> str:
    """Timings as a booktabs tabular: component, ours (ms, Hz), paper (ms, Hz)."""
    names = {"f_reg_ms": r"$F_{reg}$", "localization_pf_ms": r"RNR-Map++ w/ PF", "loc_nerf_ms": "Loc-NeRF",
             "optim_ms": "RNR-Map w/ Optim.", "loc_nerf_ratio": r"Loc-NeRF / ours", "optim_ratio": r"Optim. / ours"}
    lines = [r"\begin{tabular}{l|cc|cc}", r"\toprule",
             r"\textbf{Component} & \multicolumn{2}{c|}{\textbf{Ours}} & \multicolumn{2}{c}{\textbf{Paper}} \\",
             r" & ms & Hz & ms & Hz \\", r"\midrule"]
    for k in TIMES:
        lines.append(f"{names[k]} & {fmt(bench[k], 1)} & {fmt(hz(bench[k]), 2)} & {PAPER_BENCH[k]:.1f} & "
                     f"{hz(PAPER_BENCH[k]):.2f} " + r"\\")
    lines.append(r"\midrule")
    for k in RATIOS:
        lines.append(rf"{names[k]} & \multicolumn{{2}}{{c|}}{{{fmt(bench[k], 1)}$\times$}} & "
                     rf"\multicolumn{{2}}{{c}}{{{PAPER_BENCH[k]:.1f}$\times$}} \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
