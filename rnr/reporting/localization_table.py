"""Table II (localization on the test scenes): checked metrics, Markdown and LaTeX in the paper's layout.

Metrics per method: ``e_dist`` mean distance error [m], ``e_ori`` mean absolute yaw error [deg],
``rr`` fraction of frames with e_dist below ``eval_localization.success_m`` (the paper's RR, 0.5 m),
``ms`` median localization time per frame [ms] (eval_localization reports the median).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rnr.errors import DataError
from rnr.reporting.inputs import fmt, hz, mapping, number, numeric_extras, section
from rnr.reporting.localization_common import COMMON_ONLY, common_caption, grouped, partial

METHODS = ("loc_nerf", "rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf")  # the paper's row order
OPTIONAL_METHODS = ("rnr_map_pp_pf_cluster", "map_centre")  # beyond the paper: a row when localization.json has it
METHOD_LABELS = {"loc_nerf": "Loc-NeRF", "rnr_map": "RNR-Map", "rnr_map_pf": "RNR-Map w/ PF",
                 "rnr_map_pp": "RNR-Map++", "rnr_map_pp_pf": "RNR-Map++ w/ PF",
                 "rnr_map_pp_pf_cluster": "RNR-Map++ w/ PF, cluster read-out (beyond the paper)",
                 "map_centre": "Map centre (no image; trivial baseline)",
                 "rnr_map_optim": "RNR-Map w/ Optim. (Table III's baseline)"}
LATEX_LABELS = METHOD_LABELS | {"rnr_map_pp_pf_cluster": "RNR-Map++ w/ PF (cluster)", "map_centre": "Map centre",
                                "rnr_map_optim": "RNR-Map w/ Optim."}
KEYS = ("e_dist", "e_ori", "rr", "ms")
# Table II of the paper (ScanNet test scenes): e_dist [m], e_ori [deg], RR [fraction], time [ms];
# the paper quotes times only for RNR-Map++ w/ PF (33.8 ms) and Loc-NeRF (2340 ms), in its text.
PAPER_TABLE_II: dict[str, dict[str, float | None]] = {
    "loc_nerf": {"e_dist": 1.472, "e_ori": 44.738, "rr": 0.443, "ms": 2340.0},
    "rnr_map": {"e_dist": 0.375, "e_ori": 14.671, "rr": 0.901, "ms": None},
    "rnr_map_pf": {"e_dist": 0.156, "e_ori": 5.804, "rr": 0.957, "ms": None},
    "rnr_map_pp": {"e_dist": 0.293, "e_ori": 10.552, "rr": 0.945, "ms": None},
    "rnr_map_pp_pf": {"e_dist": 0.119, "e_ori": 4.117, "rr": 0.971, "ms": 33.8},
}
_BOUNDS = {"e_dist": (0.0, None), "e_ori": (0.0, 180.0), "rr": (0.0, 1.0), "ms": (0.0, None)}


def localization_metrics(data: Any, path: Path | str) -> tuple[dict[str, Any], dict[str, str]]:
    """Checked ``{method: {e_dist, e_ori, rr, ms, extras...}, extras...}`` and the per-method notes.

    ``data`` is the parsed ``reports/localization.json`` (``{"localization": {...}}`` or the bare
    object). Every method of :data:`METHODS` must be there with the four keys (``null`` = not run); the
    :data:`OPTIONAL_METHODS` are checked the same way when present.
    """
    loc = section(data, "localization", path)
    out: dict[str, Any] = {}
    notes: dict[str, str] = {}
    for method in (*METHODS, *(m for m in OPTIONAL_METHODS if m in loc)):
        entry = mapping(loc, method, path, "localization")
        row = {k: number(entry, k, path, f"localization.{method}", nullable=True, lo=_BOUNDS[k][0], hi=_BOUNDS[k][1])
               for k in KEYS}
        row.update(numeric_extras(entry, set(KEYS) | {"note"}))
        if "note" in entry:
            if not isinstance(entry["note"], str):
                raise DataError(f"{path}: `localization.{method}.note` must be a string")
            notes[method] = entry["note"]
        out[method] = row
    out.update(numeric_extras(loc, set(METHODS) | set(OPTIONAL_METHODS)))
    return out, notes


FAILURE_METHODS = ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf")
_SHARES = ("near_0", "near_90", "near_180")


def _optional_entries(data: Any, name: str, keys, path: Path | str) -> list[tuple[str, dict[str, Any], str]] | None:
    """(key, entry, where) of each of ``keys`` that the optional block ``name`` of ``reports/localization.json``
    holds, in the order of ``keys``; None when the file has no such block."""
    if not isinstance(data, dict) or name not in data:
        return None
    block = mapping(data, name, path, "localization.json")
    return [(key, mapping(block, key, path, name), f"{name}.{key}") for key in keys if key in block]


def failure_headings_metrics(data: Any, path: Path | str) -> dict[str, dict[str, float | int | None]] | None:
    """The checked optional ``failure_headings`` block of ``reports/localization.json`` (None when absent):
    per method ``frames``, ``failures`` and the shares ``near_0`` / ``near_90`` / ``near_180`` of the failures'
    yaw errors and their ``residual_deg`` (see ``rnr.evaluation.localization.failure_headings``)."""
    entries = _optional_entries(data, "failure_headings", FAILURE_METHODS, path)
    if entries is None:
        return None
    out = {}
    for method, entry, where in entries:
        frames = number(entry, "frames", path, where, lo=1)
        failures = number(entry, "failures", path, where, lo=0, hi=frames)
        row: dict[str, float | int | None] = {"frames": int(frames), "failures": int(failures)}
        for key in _SHARES:
            row[key] = number(entry, key, path, where, nullable=True, lo=0.0, hi=1.0)
        row["residual_deg"] = number(entry, "residual_deg", path, where, nullable=True, lo=0.0, hi=45.0)
        out[method] = row
    return out


def failure_headings_markdown(fh: dict[str, dict[str, float | int | None]]) -> str:
    """How each method's failed frames (e_dist >= the RR threshold) are wrong in heading, as a table."""
    rows = ["| Method | failed frames | heading off by ~0° | ~90° | ~180° | median off the multiple (°) |",
            "|:--|--:|--:|--:|--:|--:|"]
    for method, r in fh.items():
        rows.append(f"| {METHOD_LABELS[method]} | {r['failures']} of {r['frames']} | "
                    + " | ".join(fmt(r[k], 0, 100.0) + ("" if r[k] is None else " %") for k in _SHARES)
                    + f" | {fmt(r['residual_deg'], 1)} |")
    return ("\n".join(rows) + "\n\nEach failure's yaw error is put at its nearest multiple of 90°: a failure "
            "~90° or ~180° off is the pose of a twin of the true view (a room that looks alike turned), one ~0° "
            "off has about the right heading at the wrong place.\n")


BREAKDOWN_METHODS = ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf", "rnr_map_pp_pf_cluster")
_COUNTS = ("failures", "start_up_failures", "lost_failures", "lost_runs", "longest_run")
_FRACTIONS = ("rr", "failure_share_of_error", "start_up_share_of_error", "rr_after_start_up")
_METRES = ("e_dist", "e_dist_median", "e_dist_localized", "e_dist_after_start_up")


def error_breakdown_metrics(data: Any, path: Path | str) -> dict[str, dict[str, float | int | None]] | None:
    """The checked optional ``error_breakdown`` block of ``reports/localization.json`` (None when absent): per
    method of :data:`BREAKDOWN_METHODS` its frames, failures, the start-up and lost parts, the longest run and
    the confident failures (see :mod:`rnr.evaluation.error_breakdown`; per-scene parts are not copied)."""
    entries = _optional_entries(data, "error_breakdown", BREAKDOWN_METHODS, path)
    if entries is None:
        return None
    out = {}
    for method, entry, where in entries:
        frames = int(number(entry, "frames", path, where, lo=1))
        row: dict[str, float | int | None] = {"frames": frames}
        for key in _COUNTS:
            row[key] = int(number(entry, key, path, where, lo=0, hi=frames))
        confident = number(entry, "confident_failures", path, where, nullable=True, lo=0, hi=frames)
        row["confident_failures"] = None if confident is None else int(confident)
        for key in _FRACTIONS:
            row[key] = number(entry, key, path, where, nullable=True, lo=0.0, hi=1.0)
        for key in _METRES:
            row[key] = number(entry, key, path, where, nullable=True, lo=0.0)
        if row["start_up_failures"] + row["lost_failures"] != row["failures"]:
            raise DataError(f"{path}: `{where}`: start-up ({row['start_up_failures']}) and lost "
                            f"({row['lost_failures']}) failures must add up to the {row['failures']} failures")
        out[method] = row
    return out


def error_breakdown_markdown(eb: dict[str, dict[str, float | int | None]]) -> str:
    """Where each method's e_dist comes from (start-up, lost tracks, the localized frames), as a table."""
    rows = ["| Method | failed frames | e_dist on the localized frames (m) | failures' share of e_dist | "
            "start-up: failed frames / share of e_dist | without the start-up: e_dist (m) / RR (%) | "
            "lost: failed frames (runs) | longest run | confidently wrong |", "|:--|--:|--:|--:|--:|--:|--:|--:|--:|"]
    for method, r in eb.items():
        conf = "–" if r["confident_failures"] is None else str(r["confident_failures"])
        rows.append(f"| {METHOD_LABELS[method]} | {r['failures']} of {r['frames']} | {fmt(r['e_dist_localized'], 3)} | "
                    f"{fmt(r['failure_share_of_error'], 0, 100.0)} % | {r['start_up_failures']} / "
                    f"{fmt(r['start_up_share_of_error'], 0, 100.0)} % | {fmt(r['e_dist_after_start_up'], 3)} / "
                    f"{fmt(r['rr_after_start_up'], 1, 100.0)} | {r['lost_failures']} ({r['lost_runs']}) | "
                    f"{r['longest_run']} | {conf} |")
    return ("\n".join(rows) + "\n\nA failed frame: e_dist at or above RR's threshold (`eval_localization.success_m`). "
            "Start-up: a run of "
            "failed frames from a sequence's first frame (not localized yet); lost: every other failed frame "
            "(localized, then off). Confidently wrong: failed frames on which the filter reported itself converged "
            "(particle spread below `particle_filter.converged_m`: settled on a wrong mode); – where a method "
            "reports no convergence (correlation alone).\n")


PAIRS = {"rnr_map_pp_vs_rnr_map": ("rnr_map", "rnr_map_pp"),
         "rnr_map_pp_pf_vs_rnr_map_pf": ("rnr_map_pf", "rnr_map_pp_pf")}


def paired_metrics(data: Any, path: Path | str) -> dict[str, dict[str, float | int]] | None:
    """The checked optional ``paired`` block of ``reports/localization.json`` (None when absent): per pair
    ``frames``, ``rr_a``, ``rr_b``, ``only_a``, ``only_b``, ``rr_p``, ``e_dist_diff``, ``b_closer``, ``e_dist_p``
    (see ``rnr.evaluation.localization.paired_comparison``)."""
    entries = _optional_entries(data, "paired", PAIRS, path)
    if entries is None:
        return None
    out = {}
    for pair, entry, where in entries:
        frames = number(entry, "frames", path, where, lo=1)
        row: dict[str, float | int] = {"frames": int(frames)}
        for key in ("only_a", "only_b", "b_closer"):
            row[key] = int(number(entry, key, path, where, lo=0, hi=frames))
        for key in ("rr_a", "rr_b", "rr_p", "e_dist_p"):
            row[key] = number(entry, key, path, where, lo=0.0, hi=1.0)
        row["e_dist_diff"] = number(entry, "e_dist_diff", path, where)
        out[pair] = row
    return out


def paired_markdown(pairs: dict[str, dict[str, float | int]]) -> str:
    """RNR-Map++ against RNR-Map frame by frame, without and with the filter, as a table."""
    rows = ["| RNR-Map++ against | RR (RNR-Map → RNR-Map++) | succeeds alone (RNR-Map / RNR-Map++) | McNemar p | "
            "mean e_dist change | RNR-Map++ closer on | Wilcoxon p |", "|:--|--:|--:|--:|--:|--:|--:|"]
    for pair, r in pairs.items():
        a = METHOD_LABELS[PAIRS[pair][0]]
        rows.append(f"| {a} | {fmt(r['rr_a'], 1, 100.0)} → {fmt(r['rr_b'], 1, 100.0)} % | "
                    f"{r['only_a']} / {r['only_b']} frames | {r['rr_p']:.3f} | {r['e_dist_diff']:+.3f} m | "
                    f"{r['b_closer']} of {r['frames']} frames | {r['e_dist_p']:.3g} |")
    return ("\n".join(rows) + "\n\nThe same frames, odometry and seeds for both. McNemar: the exact binomial "
            "test of the frames that only one method gets within the RR threshold; Wilcoxon: the signed-rank test "
            "of the paired distance errors. Both take the frames as independent, which frames of one sequence "
            "are not, so the real p-values are larger: a large p means the difference is within chance.\n")


def shown_methods(loc: dict[str, Any]) -> list[str]:
    """The rows of the table: the paper's methods, then the optional ones that were run."""
    return [m for m in (*METHODS, *OPTIONAL_METHODS) if m in loc]


def table_rows(loc: dict[str, Any], common: dict[str, Any] | None = None) -> list[str]:
    """Table II's rows: :func:`shown_methods`, and after Loc-NeRF those of the common frames only (RNR-Map w/
    Optim.)."""
    rows = shown_methods(loc)
    extra = [m for m in COMMON_ONLY if common is not None and m in common["methods"] and m not in loc]
    at = rows.index("loc_nerf") + 1
    return rows[:at] + extra + rows[at:]


def _cell(value: float | None, paper: float | None, digits: int, scale: float = 1.0, empty: str = "n/a") -> str:
    ours = empty if value is None else fmt(value, digits, scale)
    return f"{ours} ({fmt(paper, digits, scale) if paper is not None else '–'})"


def _ours(method: str, loc: dict[str, Any], common: dict[str, Any] | None) -> dict[str, float | None]:
    """The full-sequence numbers of a row: None where it ran on fewer frames (its time is kept: a per-frame
    cost)."""
    r = loc[method] if method in loc else common["methods"][method]
    if partial(common, method):
        return dict.fromkeys(KEYS) | {"ms": r["ms"]}
    return {k: r[k] for k in KEYS}


def localization_markdown(loc: dict[str, Any], notes: dict[str, str] | None = None,
                          common: dict[str, Any] | None = None) -> str:
    """Table II in Markdown, each cell 'ours (paper)'; a time column and its rate in Hz; with ``common``
    (:func:`rnr.reporting.localization_common.common_frames_metrics`), a column group of every row on the frames
    every method ran on, the full-sequence cells of the rows that ran on fewer frames left empty (–)."""
    split = grouped(common)
    first = f"full sequences ({common['sequence_frames']} frames): " if split else ""
    header = f"| Method | {first}e_dist (m) ↓ | e_ori (°) ↓ | RR (%) ↑ | time (ms) ↓ | rate (Hz) ↑ |"
    rule = "|:--|--:|--:|--:|--:|--:|"
    if split:
        header += f" on the {common['frames']} frames every method ran on: e_dist (m) ↓ | e_ori (°) ↓ | RR (%) ↑ |"
        rule += "--:|--:|--:|"
    rows = [header, rule]
    for method in table_rows(loc, common):
        r, p = _ours(method, loc, common), PAPER_TABLE_II.get(method, dict.fromkeys(KEYS))
        label = METHOD_LABELS[method] + (" ¹" if notes and method in notes else "")
        rate, paper_rate = hz(r["ms"]), hz(p["ms"])
        empty = "–" if partial(common, method) else "n/a"
        line = (f"| {label} | {_cell(r['e_dist'], p['e_dist'], 3, empty=empty)} | "
                f"{_cell(r['e_ori'], p['e_ori'], 3, empty=empty)} | {_cell(r['rr'], p['rr'], 1, 100.0, empty)} | "
                f"{_cell(r['ms'], p['ms'], 1)} | {_cell(rate, paper_rate, 2)} |")
        if split:
            c = common["methods"][method]
            line += f" {fmt(c['e_dist'], 3)} | {fmt(c['e_ori'], 3)} | {fmt(c['rr'], 1, 100.0)} |"
        rows.append(line)
    cells = "Each full-sequence cell" if split else "Each cell"
    text = "\n".join(rows) + (f"\n\n{cells}: ours (the paper's, ScanNet test scenes; – where the paper gives "
                              f"none){'; each cell on the common frames: ours' if split else ''}.\n")
    if common is not None:
        text += common_caption(common)
    for method, note in (notes or {}).items():
        text += f"¹ {METHOD_LABELS[method]}: {note}\n"
    return text


_COLUMNS = (("e_dist", 3, 1.0, True), ("e_ori", 3, 1.0, True), ("rr", 1, 100.0, False), ("ms", 1, 1.0, True))
"""Table II's columns: key, decimals, scale, lower is better."""


def _bold_best(values: dict[str, float | None], lower: bool, digits: int, scale: float,
               empty: dict[str, str]) -> dict[str, str]:
    """Each row's cell of one column, the best in bold (``empty[row]`` where a row has none)."""
    known = [v for v in values.values() if v is not None]
    best = ((min if lower else max)(known)) if known else None
    return {m: empty[m] if v is None else (rf"\textbf{{{fmt(v, digits, scale)}}}" if v == best else
                                           fmt(v, digits, scale)) for m, v in values.items()}


def localization_latex(loc: dict[str, Any], common: dict[str, Any] | None = None) -> str:
    """Table II as a booktabs tabular in the paper's layout (ours; best of each column in bold); with
    ``common``, a column group of every row on the frames every method ran on."""
    split = grouped(common)
    rows = table_rows(loc, common)
    full = {m: _ours(m, loc, common) for m in rows}
    empty = {m: "--" if partial(common, m) else "n/a" for m in rows}
    cells = {m: [] for m in rows}
    for k, digits, scale, lower in _COLUMNS:
        for m, text in _bold_best({m: full[m][k] for m in rows}, lower, digits, scale, empty).items():
            cells[m].append(text)
    head = (r"\textbf{Method} & $\boldsymbol{e_{dist}(m)}$ $\downarrow$ & "
            r"$\boldsymbol{e_{ori}(^{\circ})}$ $\downarrow$ & \textbf{RR(\%)} $\uparrow$ & "
            r"\textbf{Time(ms)} $\downarrow$")
    lines = [r"\begin{tabular}{l|cccc" + ("|ccc}" if split else "}"), r"\toprule"]
    if split:
        for k, digits, scale, lower in _COLUMNS[:3]:
            values = {m: common["methods"][m][k] for m in rows}
            for m, text in _bold_best(values, lower, digits, scale, dict.fromkeys(rows, "n/a")).items():
                cells[m].append(text)
        lines.append(rf" & \multicolumn{{4}}{{c|}}{{Full sequences ({common['sequence_frames']} frames)}} & "
                     rf"\multicolumn{{3}}{{c}}{{The {common['frames']} frames every method ran on}} \\")
        head += (r" & $\boldsymbol{e_{dist}(m)}$ $\downarrow$ & $\boldsymbol{e_{ori}(^{\circ})}$ $\downarrow$ & "
                 r"\textbf{RR(\%)} $\uparrow$")
    lines += [head + r" \\", r"\midrule"]
    for method in rows:
        if method in ("rnr_map", "rnr_map_pp", *OPTIONAL_METHODS):
            lines.append(r"\midrule")
        lines.append(f"{LATEX_LABELS[method]} & " + " & ".join(cells[method]) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
