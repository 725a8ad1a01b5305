"""The ``report`` stage: every stage's metrics in one ``reports/metrics.json``, Tables I-III and ``reports/README.md``.

Input files (the stages that write them must follow these schemas; extra keys are allowed:
finite numbers and objects of them are copied into ``metrics.json``, anything else is ignored)

``reports/recon.json`` (stage ``recon_report``, :func:`rnr.reporting.recon_table.recon_metrics`)::

    {"recon": {"<weight>_<pe>": {"seen": {"psnr": dB, "ssim": 0-1, "lpips": float | null},
                                 "full": {"psnr", "ssim", "lpips", "map_gain_db": dB},
                                 "observed_cells_median": int}}}       # tags false_false ... true_true

``reports/localization.json`` (stage ``eval_localization``; Table II)::

    {"localization": {"<method>": {"e_dist": m,          # mean distance error over the evaluated frames
                                   "e_ori": deg,         # mean absolute yaw error, degrees in [0, 180]
                                   "rr": fraction,       # frames with e_dist < localization.success_m, in [0, 1]
                                   "ms": ms,             # mean localization time per frame
                                   "note": "..."},       # optional: shown under the table (e.g. why n/a)
                      "frames": int, ...},               # optional extras (frames, scenes, rotations, ...)
     "failure_headings": {"<method>": {"frames", "failures",  # optional: how failed frames are wrong in
                                       "near_0", "near_90", "near_180", "residual_deg"}},  # heading
     "paired": {"rnr_map_pp_vs_rnr_map" | "rnr_map_pp_pf_vs_rnr_map_pf":  # optional: b against a, frame by
                {"frames", "rr_a", "rr_b", "only_a", "only_b", "rr_p", "e_dist_diff", "b_closer", "e_dist_p"}},
     "error_breakdown": {"<method>": {"frames", "e_dist", "rr", "failures", "start_up_failures",  # optional:
                                      "lost_failures", "confident_failures", ...}}}  # where e_dist comes from

    methods: rnr_map, rnr_map_pf, rnr_map_pp, rnr_map_pp_pf, loc_nerf (``rnr_map_pp`` = the proposed
    model picked by ``weight`` / ``pe``; ``_pf`` = with the particle filter); a value may be null
    (not run), shown as n/a.

``reports/navigation.json`` (stage ``navigate``; Table III)::

    {"navigation": {"<method>": {"laboratory": {"k": successes, "n": episodes},
                                 "corridor": {"k": int, "n": int},
                                 "total": {"k", "n"},     # optional; must equal the sum of the environments
                                 "loc_ms": ms}}}          # mean localization time per navigation step

    methods: rnr_nav, rnr_map_optim. A ``success`` given beside k / n must equal k / n.

``reports/bench.json`` (stage ``bench``)::

    {"bench": {"f_reg_ms": ms,            # F_reg per frame
               "localization_pf_ms": ms,  # proposed correlation localizer + particle filter, per frame
               "loc_nerf_ms": ms,         # Loc-NeRF per frame
               "optim_ms": ms,            # RNR-Map's optimisation-based tracking per frame
               "loc_nerf_ratio": x,       # loc_nerf_ms / localization_pf_ms (paper 2340 / 33.8 = 69.2)
               "optim_ratio": x,          # optim_ms / localization_pf_ms (paper 248 / 39.4 = 6.3)
               "device": "..."}}          # optional: what the timings ran on

``reports/replay.json`` (stage ``replay_jackal``; optional in ``collect``, a row per replayed track)::

    {"replay": {"laboratory": {"localization_pf": {"e_dist", "e_ori", "rr", "ms"},
                               "localization_correlation": {...},
                               "localization_nav": {..., "start_checks": [{"frame": int, "found": bool}, ...]},
                               "occupancy": {"obstacle_recall", "free_precision", "free_coverage"}},
                "corridor": {...}}}

``data/prepared/manifest.json`` (stage ``prepare_data``): scenes and frames kept / dropped per split.
``reports/stages/<stage>.json`` (optional): a ``seconds`` field becomes ``stages.<stage>.seconds``.

The keyed form above is canonical; a file holding the inner object bare is accepted too.

Output ``reports/metrics.json``::

    {"headline": {"recon_full_psnr", "loc_rr_pf", "nav_success", "loc_ms"},   # the proposed model's
     "recon": {...}, "localization": {method: {e_dist, e_ori, rr, ms}},
     "localization_failures": {method: {frames, failures, near_0, near_90, near_180, residual_deg}},
     "localization_paired": {pair: {frames, rr_a, rr_b, only_a, only_b, rr_p, e_dist_diff, b_closer, e_dist_p}},
     "localization_breakdown": {method: {frames, failures, start_up_failures, lost_failures, ...}},
     "navigation": {method: {laboratory|corridor|total: {success, k, n}, loc_ms}},
     "bench": {...}, "replay": {env: {track: {e_dist, e_ori, rr, ms}, occupancy: {...}}},
     "stages": {name: {"seconds": s}}}
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rnr.errors import DataError
from rnr.io.atomic import atomic_write_json, atomic_write_text
from rnr.reporting.bench_table import bench_latex, bench_markdown, bench_metrics
from rnr.reporting.inputs import mapping, number, read_json, section
from rnr.reporting.localization_table import (
    error_breakdown_markdown,
    error_breakdown_metrics,
    failure_headings_markdown,
    failure_headings_metrics,
    localization_latex,
    localization_markdown,
    localization_metrics,
    paired_markdown,
    paired_metrics,
)
from rnr.reporting.navigation_table import navigation_latex, navigation_markdown, navigation_metrics
from rnr.reporting.reading import reading, targets, targets_markdown
from rnr.reporting.recon_table import METRICS as RECON_METRICS
from rnr.reporting.recon_table import VARIANT_ORDER, map_contribution_markdown, table_markdown
from rnr.reporting.replay_table import replay_markdown, replay_metrics

# input name -> (path relative to the repository root, the stage that writes it)
INPUTS = {
    "recon": ("reports/recon.json", "recon_report"),
    "localization": ("reports/localization.json", "eval_localization"),
    "navigation": ("reports/navigation.json", "navigate"),
    "bench": ("reports/bench.json", "bench"),
    "replay": ("reports/replay.json", "replay_jackal"),
    "manifest": ("data/prepared/manifest.json", "prepare_data"),
}
STAGES_DIR = "reports/stages"
FIGURES_DIR = "figures"  # under the report folder
FIGURE_CAPTIONS = {
    "recon_samples": "Renders from the test maps: ground truth, RNR-Map, RNR-Map++ (the paper's Fig. 4)",
    "weight_maps": "Pixel weights of the RNR-Map++ encoder (the paper's Fig. 3)",
}


def variant_tag(weight: bool, pe: bool) -> str:
    """The recon variant tag of the proposed model, e.g. ``true_true``."""
    return f"{str(weight).lower()}_{str(pe).lower()}"


@dataclass
class RunInfo:
    """What the README says about the run besides the metrics (all optional)."""

    profile: str = "default"
    params_diff: list[tuple[str, Any, Any]] = field(default_factory=list)  # (key, default, value)
    data: dict[str, dict[str, Any]] | None = None  # rnr.reporting.environment.data_summary
    packages: dict[str, str] = field(default_factory=dict)
    machine: dict[str, Any] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)  # PNG names under reports/figures
    lpips_reason: str = ""


@dataclass
class Report:
    """Checked metrics plus the side information the tables need."""

    metrics: dict[str, Any]
    proposed: str
    loc_notes: dict[str, str] = field(default_factory=dict)
    bench_device: str = ""


def recon_section(data: Any, path: Path | str) -> dict[str, Any]:
    """Checked ``recon`` metrics: every variant with Seen / Full PSNR, SSIM (LPIPS may be null)."""
    recon = section(data, "recon", path)
    for tag in VARIANT_ORDER:
        variant = mapping(recon, tag, path, "recon")
        for subset in ("seen", "full"):
            entry = mapping(variant, subset, path, f"recon.{tag}")
            for m in RECON_METRICS:
                number(entry, m, path, f"recon.{tag}.{subset}", nullable=(m == "lpips"))
    return recon


def stage_seconds(stage_metrics: dict[str, Any]) -> dict[str, dict[str, float]]:
    """``{stage: {"seconds": s}}`` for the stage metrics that carry a numeric ``seconds``."""
    out = {}
    for name, data in sorted(stage_metrics.items()):
        s = data.get("seconds") if isinstance(data, dict) else None
        if isinstance(s, (int, float)) and not isinstance(s, bool):
            out[name] = {"seconds": float(s)}
    return out


def headline(metrics: dict[str, Any], proposed: str) -> dict[str, float | None]:
    """The four numbers to watch across experiments, all of the proposed model."""
    loc = metrics["localization"]["rnr_map_pp_pf"]
    return {"recon_full_psnr": metrics["recon"][proposed]["full"]["psnr"], "loc_rr_pf": loc["rr"],
            "nav_success": metrics["navigation"]["rnr_nav"]["total"]["success"], "loc_ms": loc["ms"]}


def collect(raw: dict[str, Any], proposed: str, paths: dict[str, str] | None = None) -> Report:
    """Check the parsed inputs (``raw[name]`` for recon, localization, navigation, bench; optional
    ``raw["replay"]`` and ``raw["stages"]`` = ``{stage: metrics}``) and nest them into the ``metrics.json`` layout."""
    paths = paths or {k: v[0] for k, v in INPUTS.items()}
    if proposed not in VARIANT_ORDER:
        raise ValueError(f"proposed variant {proposed!r} is not one of {VARIANT_ORDER}")
    recon = recon_section(raw["recon"], paths["recon"])
    loc, notes = localization_metrics(raw["localization"], paths["localization"])
    nav = navigation_metrics(raw["navigation"], paths["navigation"])
    bench, device = bench_metrics(raw["bench"], paths["bench"])
    metrics: dict[str, Any] = {"headline": {}, "recon": recon, "localization": loc, "navigation": nav, "bench": bench}
    failures = failure_headings_metrics(raw["localization"], paths["localization"])
    if failures:
        metrics["localization_failures"] = failures
    pairs = paired_metrics(raw["localization"], paths["localization"])
    if pairs:
        metrics["localization_paired"] = pairs
    breakdown = error_breakdown_metrics(raw["localization"], paths["localization"])
    if breakdown:
        metrics["localization_breakdown"] = breakdown
    if raw.get("replay") is not None:
        metrics["replay"] = replay_metrics(raw["replay"], paths.get("replay", INPUTS["replay"][0]))
    seconds = stage_seconds(raw.get("stages", {}))
    if seconds:
        metrics["stages"] = seconds
    metrics["headline"] = headline(metrics, proposed)
    return Report(metrics, proposed, notes, device)


def load_inputs(root: Path | str = ".") -> dict[str, Any]:
    """Parse every input under ``root``; a missing file is a DataError naming it and its stage."""
    root = Path(root)
    raw = {name: read_json(root / path, stage) for name, (path, stage) in INPUTS.items()}
    raw["stages"] = {p.stem: read_json(p, p.stem) for p in sorted((root / STAGES_DIR).glob("*.json"))}
    return raw


def lpips_reason(stage_metrics: dict[str, Any]) -> str:
    """Why LPIPS is missing, from the eval_recon stage metrics ('' when it was computed)."""
    for name, data in sorted(stage_metrics.items()):
        if name.startswith("eval_recon_") and isinstance(data, dict) and data.get("lpips_available") is False:
            return str(data.get("lpips_reason", "not computed"))
    return ""


# --------------------------------------------------------------------------- README


def _yes(flag: bool) -> str:
    return "✓" if flag else "✗"


def _what_was_run(report: Report, info: RunInfo) -> str:
    weight, pe = (s == "true" for s in report.proposed.split("_"))
    lines = [f"* **Profile:** `{info.profile}`. **Proposed model:** Weight {_yes(weight)}, PE {_yes(pe)} "
             f"(`weight: {str(weight).lower()}`, `pe: {str(pe).lower()}`).", ""]
    if info.params_diff:
        lines += ["Params that differ from the defaults in `rnr/config.py`:", "", "| param | default | this run |",
                  "|:--|:--|:--|"]
        lines += [f"| `{k}` | `{d!r}` | `{v!r}` |" for k, d, v in info.params_diff]
    else:
        lines.append("Every param has its default value (`rnr/config.py`).")
    if info.data:
        lines += ["", "| split | source | scenes | frames kept | frames dropped |", "|:--|:--|--:|--:|:--|"]
        for split, d in info.data.items():
            dropped = ", ".join(f"{n} {reason}" for reason, n in sorted(d["frames_dropped"].items())) or "0"
            lines.append(f"| {split} | {d['source']} | {d['scenes']} | {d['frames_kept']} | {dropped} |")
    if info.packages:
        lines += ["", "**Software:** " + ", ".join(f"{k} {v}" for k, v in info.packages.items()) + "."]
    if info.machine:
        m = info.machine
        threads = f", torch threads {m['torch_threads']}" if "torch_threads" in m else ""
        lines.append(f"**Machine (report stage):** {m.get('cpu', '?')}, {m.get('cores', '?')} logical cores "
                     f"({m.get('cores_usable', '?')} usable{threads}); GPU: {m.get('gpu', 'none')}; {m.get('os', '')}.")
    if report.bench_device:
        lines.append(f"**Timings (bench stage) ran on:** {report.bench_device}.")
    return "\n".join(lines) + "\n"


def _figures(info: RunInfo) -> str:
    if not info.figures:
        return "No figures were found under `reports/figures/`.\n"
    out = []
    for name in info.figures:
        stem = Path(name).stem
        caption = FIGURE_CAPTIONS.get(stem)
        if caption is None and stem.startswith("loss_"):
            caption = f"Autoencoder training loss, variant {stem[5:]} (weight_pe)"
        out.append(f"**{caption or stem}**\n\n![{caption or stem}]({FIGURES_DIR}/{name})\n")
    return "\n".join(out)


def _stage_times(metrics: dict[str, Any]) -> str:
    stages = metrics.get("stages", {})
    if not stages:
        return "No stage reported its run time.\n"
    rows = ["| stage | seconds | minutes |", "|:--|--:|--:|"]
    rows += [f"| `{n}` | {s['seconds']:.1f} | {s['seconds'] / 60:.1f} |" for n, s in stages.items()]
    total = sum(s["seconds"] for s in stages.values())
    rows.append(f"| **sum** | **{total:.1f}** | **{total / 60:.1f}** |")
    note = "Times as each stage measured itself; a stage restored from the cache keeps its old time."
    return "\n".join(rows) + f"\n\n{note}\n"


def render_readme(report: Report, info: RunInfo) -> str:
    """``reports/README.md``: reading, claims, what was run, Tables I-III beside the paper, figures, stage times."""
    m = report.metrics
    data_sources = info.data
    parts = [
        "# Results\n",
        "Generated by the `report` stage (`python -m stages.report`) from the stages' metrics; do not edit. "
        "Every number is in [`metrics.json`](metrics.json) (`dvc metrics show`, `dvc exp show`).\n",
        "## Reading\n", reading(m, report.proposed, info.profile, data_sources),
        "### The paper's claims, checked\n", targets_markdown(targets(m, report.proposed)),
        "## What was run\n", _what_was_run(report, info),
        "## Table I: rendering quality (Weight x PE)\n",
        table_markdown({"recon": m["recon"]}, info.lpips_reason),
        "How much the renders owe to the map:\n", map_contribution_markdown({"recon": m["recon"]})
        if all("map_gain_db" in m["recon"][t]["full"] for t in VARIANT_ORDER) else "",
        "## Table II: localization\n", localization_markdown(m["localization"], report.loc_notes),
        *(("How the failed frames are wrong:\n", failure_headings_markdown(m["localization_failures"]))
          if "localization_failures" in m else ()),
        *(("RNR-Map++ against RNR-Map, frame by frame:\n", paired_markdown(m["localization_paired"]))
          if "localization_paired" in m else ()),
        *(("Where the distance error comes from:\n", error_breakdown_markdown(m["localization_breakdown"]))
          if "localization_breakdown" in m else ()),
        "## Table III: navigation\n", navigation_markdown(m["navigation"]),
        *(("## Replay of the recorded Jackal drives\n", replay_markdown(m["replay"])) if "replay" in m else ()),
        "## Run times of the components\n", bench_markdown(m["bench"], report.bench_device),
        "## Figures\n", _figures(info),
        "## Stage times\n", _stage_times(m),
    ]
    return "\n".join(p for p in parts if p)


def write_report(report: Report, info: RunInfo, out_dir: Path | str) -> list[Path]:
    """Write ``metrics.json``, ``README.md``, ``tables/{localization,navigation,bench}.{md,tex}`` and (with a
    replay) ``tables/replay.md`` atomically."""
    out_dir = Path(out_dir)
    m = report.metrics
    files = {
        "tables/localization.md": localization_markdown(m["localization"], report.loc_notes),
        "tables/localization.tex": localization_latex(m["localization"]),
        "tables/navigation.md": navigation_markdown(m["navigation"]),
        "tables/navigation.tex": navigation_latex(m["navigation"]),
        "tables/bench.md": bench_markdown(m["bench"], report.bench_device),
        "tables/bench.tex": bench_latex(m["bench"]),
        "README.md": render_readme(report, info),
    }
    if "replay" in m:
        files["tables/replay.md"] = replay_markdown(m["replay"])
    written = []
    for name, text in files.items():
        atomic_write_text(out_dir / name, text)
        written.append(out_dir / name)
    atomic_write_json(out_dir / "metrics.json", m)
    written.append(out_dir / "metrics.json")
    return written


def figures_in(out_dir: Path | str) -> list[str]:
    """PNG names under ``<out_dir>/figures`` (sorted)."""
    return sorted(p.name for p in (Path(out_dir) / FIGURES_DIR).glob("*.png"))


def render_from_metrics(metrics: dict[str, Any], out_dir: Path | str, proposed: str = "true_true",
                        info: RunInfo | None = None) -> Report:
    """Check a metrics dict in the ``metrics.json`` layout (``headline`` / ``replay`` / ``stages`` optional) and
    write the report from it into ``out_dir``; returns the checked report."""
    missing = [k for k in ("recon", "localization", "navigation", "bench") if k not in metrics]
    if missing:
        raise DataError(f"metrics: missing section(s) {', '.join(missing)}")
    raw = {k: {k: metrics[k]} for k in ("recon", "localization", "navigation", "bench")}
    raw["stages"] = metrics.get("stages", {})
    if "localization_failures" in metrics:
        raw["localization"]["failure_headings"] = metrics["localization_failures"]
    if "localization_paired" in metrics:
        raw["localization"]["paired"] = metrics["localization_paired"]
    if "localization_breakdown" in metrics:
        raw["localization"]["error_breakdown"] = metrics["localization_breakdown"]
    if "replay" in metrics:
        raw["replay"] = {"replay": metrics["replay"]}
    report = collect(raw, proposed, paths={k: f"metrics[{k!r}]" for k in INPUTS})
    info = info or RunInfo(figures=figures_in(out_dir))
    write_report(report, info, out_dir)
    return report
