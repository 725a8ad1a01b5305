"""Per-component timings (the paper's quoted run times) beside ours: checked metrics, Markdown and LaTeX."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rnr.errors import DataError
from rnr.reporting.inputs import fmt, hz, number, numeric_extras, section

TIMES = ("f_reg_ms", "localization_pf_ms", "loc_nerf_ms", "optim_ms")
RATIOS = ("loc_nerf_ratio", "optim_ratio")
GSN = {"loc_nerf_gsn_ms": "loc_nerf_ms", "optim_gsn_ms": "optim_ms",
       "loc_nerf_gsn_ratio": "loc_nerf_ratio", "optim_gsn_ratio": "optim_ratio"}
"""The optional rows of the baselines with a GSN-sized renderer (``bench.gsn_renderer``) and the paper's
figure each is set beside."""
LABELS = {
    "f_reg_ms": "F_reg (register one RGB-D frame into the map)",
    "localization_pf_ms": "RNR-Map++ localization w/ PF, per frame",
    "loc_nerf_ms": "Loc-NeRF, per frame",
    "optim_ms": "RNR-Map optimisation-based tracking, per frame",
    "loc_nerf_ratio": "Loc-NeRF time / ours (w/ PF)",
    "optim_ratio": "optimisation time / ours (w/ PF)",
    "loc_nerf_gsn_ms": "Loc-NeRF, per frame, GSN-sized renderer",
    "optim_gsn_ms": "optimisation-based tracking, per frame, GSN-sized renderer",
    "loc_nerf_gsn_ratio": "Loc-NeRF time / ours, GSN-sized renderer",
    "optim_gsn_ratio": "optimisation time / ours, GSN-sized renderer",
}
GSN_NOTE = ("The rendering baselines cost what their renderer costs: the paper's Loc-NeRF renders with its own "
            "NeRF (64 coarse + 64 fine samples per ray), ours with this project's renderer (`model.renderer`); "
            "the GSN-sized rows time them again at configs/paper.yaml's renderer sizes (8 layers x 128, 64 "
            "samples), in the same run. Our localizer renders nothing.")

# The paper's run times (i7-10875H + RTX 2070 Super): F_reg 12.1 ms (82.6 Hz), localization w/ PF
# 33.8 ms (29.6 Hz, ScanNet size), Loc-NeRF 2340 ms (0.43 Hz), optimisation 248 ms (4.03 Hz, Kinect
# size, against RNR-Nav's 39.4 ms there: "more than six times faster").
PAPER_BENCH: dict[str, float] = {
    "f_reg_ms": 12.1, "localization_pf_ms": 33.8, "loc_nerf_ms": 2340.0, "optim_ms": 248.0,
    "loc_nerf_ratio": 2340.0 / 33.8, "optim_ratio": 248.0 / 39.4,
}


def _present(bench: dict[str, Any], keys: tuple[str, ...]) -> list[str]:
    """``keys`` followed by those GSN rows whose base key is among them and that were measured."""
    extra = [k for k, base in GSN.items() if base in keys and bench.get(k) is not None]
    return [*keys, *extra]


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
    for k in _present(bench, TIMES):
        paper = PAPER_BENCH[GSN.get(k, k)]
        rows.append(f"| {LABELS[k]} | {fmt(bench[k], 1)} | {fmt(hz(bench[k]), 2)} | {paper:.1f} | {hz(paper):.2f} |")
    rows += ["", "| ratio | ours | paper |", "|:--|--:|--:|"]
    for k in _present(bench, RATIOS):
        rows.append(f"| {LABELS[k]} | {fmt(bench[k], 1)}× | {PAPER_BENCH[GSN.get(k, k)]:.1f}× |")
    where = f"Ours measured on: {device}. " if device else ""
    gsn = f" {GSN_NOTE}" if any(bench.get(k) is not None for k in GSN) else ""
    return ("\n".join(rows) + f"\n\n{where}The paper's: an Intel i7-10875H laptop with an RTX 2070 Super; its "
            f"optimisation ratio is against RNR-Nav's 39.4 ms at the Kinect image size.{gsn}\n")


def bench_latex(bench: dict[str, Any]) -> str:
    """Timings as a booktabs tabular: component, ours (ms, Hz), paper (ms, Hz)."""
    names = {"f_reg_ms": r"$F_{reg}$", "localization_pf_ms": r"RNR-Map++ w/ PF", "loc_nerf_ms": "Loc-NeRF",
             "optim_ms": "RNR-Map w/ Optim.", "loc_nerf_ratio": r"Loc-NeRF / ours", "optim_ratio": r"Optim. / ours",
             "loc_nerf_gsn_ms": r"Loc-NeRF, GSN-sized renderer", "optim_gsn_ms": r"RNR-Map w/ Optim., GSN-sized",
             "loc_nerf_gsn_ratio": r"Loc-NeRF / ours, GSN-sized", "optim_gsn_ratio": r"Optim. / ours, GSN-sized"}
    lines = [r"\begin{tabular}{l|cc|cc}", r"\toprule",
             r"\textbf{Component} & \multicolumn{2}{c|}{\textbf{Ours}} & \multicolumn{2}{c}{\textbf{Paper}} \\",
             r" & ms & Hz & ms & Hz \\", r"\midrule"]
    for k in _present(bench, TIMES):
        paper = PAPER_BENCH[GSN.get(k, k)]
        lines.append(f"{names[k]} & {fmt(bench[k], 1)} & {fmt(hz(bench[k]), 2)} & {paper:.1f} & {hz(paper):.2f} "
                     + r"\\")
    lines.append(r"\midrule")
    for k in _present(bench, RATIOS):
        lines.append(rf"{names[k]} & \multicolumn{{2}}{{c|}}{{{fmt(bench[k], 1)}$\times$}} & "
                     rf"\multicolumn{{2}}{{c}}{{{PAPER_BENCH[GSN.get(k, k)]:.1f}$\times$}} \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
