"""The ``report`` stage: the headline metrics in ``reports/metrics.json``, every checked number behind the
tables in ``reports/details.json``, Tables I-III and ``reports/README.md``.

Input files (the stages that write them must follow these schemas; extra keys are allowed:
finite numbers and objects of them are copied into ``details.json``, anything else is ignored)

``reports/recon.json`` (stage ``recon_report``, :func:`rnr.reporting.recon_table.recon_metrics`)::

    {"recon": {"<weight>_<pe>": {"seen": {"psnr": dB, "ssim": 0-1, "lpips": float | null},
                                 "full": {"psnr", "ssim", "lpips", "map_gain_db": dB},
                                 "observed_cells_median": int}}}       # tags false_false ... true_true

``reports/localization.json`` (stage ``eval_localization``; Table II)::

    {"localization": {"<method>": {"e_dist": m,          # mean distance error over the evaluated frames
                                   "e_ori": deg,         # mean absolute yaw error, degrees in [0, 180]
                                   "rr": fraction,       # frames with e_dist < eval_localization.success_m, in [0, 1]
                                   "ms": ms,             # mean localization time per frame
                                   "note": "..."},       # optional: shown under the table (e.g. why n/a)
                      "frames": int, ...},               # optional extras (frames, scenes, rotations, ...)
     "failure_headings": {"<method>": {"frames", "failures",  # optional: how failed frames are wrong in
                                       "near_0", "near_90", "near_180", "residual_deg"}},  # heading
     "paired": {"rnr_map_pp_vs_rnr_map" | "rnr_map_pp_pf_vs_rnr_map_pf":  # optional: b against a, frame by
                {"frames", "rr_a", "rr_b", "only_a", "only_b", "rr_p", "e_dist_diff", "b_closer", "e_dist_p"}},
     "error_breakdown": {"<method>": {"frames", "e_dist", "rr", "failures", "start_up_failures",  # optional:
                                      "lost_failures", "confident_failures", ...}},  # where e_dist comes from
     "common_frames": {"frame_set": "...", "frames", "sequence_frames",  # optional: every method on the frames
                       "methods": {"<method>": {"e_dist", "e_ori", "rr", "ms", "frames", "frames_run"}}}}
                                               # every method ran on (rnr.reporting.localization_common)

    methods: rnr_map, rnr_map_pf, rnr_map_pp, rnr_map_pp_pf, loc_nerf (``rnr_map_pp`` = the proposed
    model picked by ``weight`` / ``pe``; ``_pf`` = with the particle filter); a value may be null
    (not run), shown as n/a.

``reports/navigation.json`` (stage ``navigate``; Table III)::

    {"navigation": {"<method>": {"laboratory": {"k": successes, "n": episodes},
                                 "corridor": {"k": int, "n": int},
                                 "total": {"k", "n"},     # optional; must equal the sum of the environments
                                 "loc_ms": ms}}}          # mean localization time per navigation step

    methods: rnr_nav, rnr_map_optim (optional: rnr_nav_check, map_centre). A ``success`` given beside k / n must
    equal k / n. Optional: ``goal_check_tuning`` (``{"table" | "tuned_on": {"data_seed", "episodes": {env: n}},
    "same_episodes": bool, "record": "..."}``: which episodes the goal check was tuned on).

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

``reports/real_bag.json`` (stage ``replay_real_bag``; optional in ``collect``: a real robot log replayed)::

    {"real_bag": {"<method>": {"e_dist", "e_ori", "rr", "ms", "frames"}},   # rnr_map, rnr_map_pf, rnr_map_pp,
     "log": {"frames", "mapping_frames", "map_frames", "localized_frames",  # rnr_map_pp_pf
             "odometry_alone": {"e_dist", "rr"}}}                           # optional

``reports/real/<scene>.json`` (stage ``eval_real``, one per scene of ``data.real``; read when ``load_inputs`` is
given the scenes): Tables I and II on a real scene, :mod:`rnr.reporting.real_table` has the schema.

``data/prepared/manifest.json`` (stage ``prepare_data``): scenes and frames kept / dropped per split.
``reports/stages/<stage>.json`` (optional): a ``seconds`` field (or, without one, the sum of ``runs[].seconds``)
becomes ``stages.<stage>.seconds``; so does the top-level ``seconds`` of the five input files above (their stages).

The keyed form above is canonical; a file holding the inner object bare is accepted too.

Output ``reports/metrics.json`` (DVC's metrics: the headline numbers only, so that ``dvc metrics show`` and
``dvc exp show`` stay readable; :func:`headline_metrics`)::

    {"headline": {"recon_full_psnr", "loc_rr_pf", "nav_success", "loc_ms"},   # the proposed model's
     "recon": {tag: {"full": {"psnr", "ssim"}}},                                # Table I
     "localization": {method: {e_dist, e_ori, rr, ms}},                         # Table II
     "navigation": {method: {laboratory|corridor|total: {success}, loc_ms}},    # Table III
     "bench": {f_reg_ms, localization_pf_ms, loc_nerf_ratio, optim_ratio},
     "replay": {env: {track: {rr}}},                                            # with a replay
     "real_bag": {method: {rr, e_dist, e_ori}}}                                 # with a real robot log

Output ``reports/details.json`` (a plain output, not a DVC metric; what the tables and README are rendered
from, and what ``--from-metrics`` reads)::

    {"headline": {...}, "recon": {...}, "localization": {method: {e_dist, e_ori, rr, ms, ...}},
     "localization_failures": {method: {frames, failures, near_0, near_90, near_180, residual_deg}},
     "localization_paired": {pair: {frames, rr_a, rr_b, only_a, only_b, rr_p, e_dist_diff, b_closer, e_dist_p}},
     "localization_breakdown": {method: {frames, failures, start_up_failures, lost_failures, ...}},
     "localization_common": {frame_set, frames, sequence_frames, methods: {method: {e_dist, e_ori, rr, ms, ...}}},
     "navigation": {method: {laboratory|corridor|total: {success, k, n}, loc_ms}},
     "navigation_tuning": {table, tuned_on, same_episodes, record},
     "bench": {...}, "replay": {env: {track: {e_dist, e_ori, rr, ms}, occupancy: {...}}},
     "real_bag": {method: {e_dist, e_ori, rr, ms, frames}, log: {...}},
     "stages": {name: {"seconds": s}}}

Every detail stays in the stages' own JSON files too (``reports/*.json``, ``reports/stages/*.json``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rnr.errors import DataError
from rnr.io.atomic import atomic_write_json, atomic_write_text
from rnr.reporting.bench_table import bench_latex, bench_markdown, bench_metrics
from rnr.reporting.inputs import mapping, number, read_json, section
from rnr.reporting.localization_common import common_frames_metrics
from rnr.reporting.localization_table import KEYS as LOC_KEYS
from rnr.reporting.localization_table import METHOD_LABELS as LOC_LABELS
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
    shown_methods,
)
from rnr.reporting.navigation_table import ENVIRONMENTS as NAV_ENVIRONMENTS
from rnr.reporting.navigation_table import navigation_latex, navigation_markdown, navigation_metrics, tuning_metrics
from rnr.reporting.reading import reading, targets, targets_markdown
from rnr.reporting.real_bag_table import HEADLINE_KEYS as REAL_BAG_KEYS
from rnr.reporting.real_bag_table import METHODS as REAL_BAG_METHODS
from rnr.reporting.real_bag_table import real_bag_markdown, real_bag_metrics
from rnr.reporting.real_table import (
    REAL_DIR,
    real_figure_captions,
    real_headline,
    real_markdown,
    real_scene_metrics,
    real_seconds,
)
from rnr.reporting.recon_table import METRICS as RECON_METRICS
from rnr.reporting.recon_table import (
    VARIANT_LABELS,
    VARIANT_ORDER,
    baseline_markdown,
    map_contribution_markdown,
    table_markdown,
)
from rnr.reporting.replay_table import replay_markdown, replay_metrics

# input name -> (path relative to the repository root, the stage that writes it)
INPUTS = {
    "recon": ("reports/recon.json", "recon_report"),
    "localization": ("reports/localization.json", "eval_localization"),
    "navigation": ("reports/navigation.json", "navigate"),
    "bench": ("reports/bench.json", "bench"),
    "replay": ("reports/replay.json", "replay_jackal"),
    "real_bag": ("reports/real_bag.json", "replay_real_bag"),
    "manifest": ("data/prepared/manifest.json", "prepare_data"),
}
STAGES_DIR = "reports/stages"
FIGURES_DIR = "figures"  # under the report folder
METRICS_FILE = "metrics.json"  # under the report folder: DVC's metrics, the headline numbers
DETAILS_FILE = "details.json"  # under the report folder: every checked number the tables show

LOCALIZERS = ("rnr_map", "proposed")  # train_localizer's foreach keys
PIPELINE_STAGES = (
    "check_params", "prepare_data", "resize", *(f"train_autoencoder_{t}" for t in VARIANT_ORDER),
    *(f"build_maps_{t}" for t in VARIANT_ORDER), *(f"eval_recon_{t}" for t in VARIANT_ORDER), "recon_report",
    *(f"train_localizer_{k}" for k in LOCALIZERS), "eval_localization", "eval_real", "record_jackal", "replay_jackal",
    "record_real_bag", "replay_real_bag",
    "navigate", "bench", "report",
)
"""The stages of dvc.yaml in its order, matrix and foreach stages by their metrics file's name (``<stage>_<item>``);
``eval_real`` (one stage per real scene) by its name, timed as the sum over its scenes."""
SUMMED_SECONDS = "runs"  # a stage metrics file without ``seconds``: the sum of its runs' (record_jackal's drives)

HEADLINE_BENCH = ("f_reg_ms", "localization_pf_ms", "loc_nerf_ratio", "optim_ratio")


def figure_captions(proposed: str = "true_true") -> dict[str, str]:
    """Caption of every figure a stage of dvc.yaml writes under ``reports/figures`` (stem -> caption), in the
    pipeline's order; the README embeds these and no other PNG (scripts write theirs there too)."""
    loss = {f"loss_{t}": f"Autoencoder training loss, variant `{t}` (weight_pe): {VARIANT_LABELS[t]}"
            for t in VARIANT_ORDER}
    return {
        **loss,
        "recon_samples": "Renders from the test maps: ground truth, the oracle (each frame's mean colour), RNR-Map, "
                         "RNR-Map++ (the paper's Fig. 4); the sensor's depth beside the rendered depths",
        "weight_maps": "Pixel weights of the RNR-Map++ encoder (the paper's Fig. 3)",
        "loss_localizer_rnr_map": "Localizer training loss and top-1 accuracy: RNR-Map (F_k, F_q, F_E on the frozen "
                                  "`false_false` encoder, plain rotation)",
        "loss_localizer_proposed": f"Localizer training loss and top-1 accuracy: RNR-Map++, the proposed model "
                                   f"(F_k, F_q, F_E on the frozen `{proposed}` encoder, weighted rotation)",
        "loc_error_cdf": "Table II: share of the test frames within each distance error, per method",
        "loc_trajectories": f"Table II: {LOC_LABELS['rnr_map_pf']} and {LOC_LABELS['rnr_map_pp_pf']} tracks over the "
                            "test maps, against the true camera track",
        "loc_heatmaps": "Table II: query images beside their correlation heatmaps (true position: white cross, "
                        "argmax: red dot)",
        "replay_jackal": "Replay of the recorded Jackal drives over their occupancy maps",
        "real_bag": "A real robot log (the HoloLens office as a ROS 2 bag): the filters' tracks over the maps of "
                    "its first part",
        "navigation_trajectories": "Table III: every episode's true track (coloured by outcome) and the estimates",
        "navigation_goal_views": "Table III: goal images beside the views where RNR-Nav + goal check stopped",
        "bench_components": "Run time of each component (median, p10-p90 whiskers)",
        "bench_scaling": "Run time against map size, rotations, particles and frames",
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


def _seconds(value: Any) -> float | None:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _reported_seconds(data: Any) -> float | None:
    """A stage's own time: its ``seconds``, else the sum of its ``runs[].seconds`` (None: it reports none)."""
    if not isinstance(data, dict):
        return None
    if _seconds(data.get("seconds")) is not None:
        return _seconds(data["seconds"])
    runs = data.get(SUMMED_SECONDS)
    if isinstance(runs, list) and runs and all(isinstance(r, dict) and _seconds(r.get("seconds")) is not None
                                               for r in runs):
        return sum(_seconds(r["seconds"]) for r in runs)
    return None


def _pipeline_order(name: str) -> tuple[int, str]:
    return (PIPELINE_STAGES.index(name) if name in PIPELINE_STAGES else len(PIPELINE_STAGES), name)


def stage_seconds(stage_metrics: dict[str, Any]) -> dict[str, dict[str, float]]:
    """``{stage: {"seconds": s}}`` for the stage metrics that report a time (see :func:`_reported_seconds`), in the
    pipeline's order (:data:`PIPELINE_STAGES`; others after it, by name)."""
    out = {}
    for name in sorted(stage_metrics, key=_pipeline_order):
        s = _reported_seconds(stage_metrics[name])
        if s is not None:
            out[name] = {"seconds": s}
    return out


RECON_HEADLINE = ("psnr", "ssim", "psnr_over_oracle", "depth_abs_m")
"""Table I's numbers in ``metrics.json``, per variant (Full set): the last two where the oracle was measured."""


def headline_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """What ``metrics.json`` holds: the headline block and the tables' headline numbers (tens of values), under
    the same keys as in ``details.json``. Table I's Full PSNR / SSIM per variant; Table II's e_dist, e_ori, RR and
    ms per method; Table III's success per method and environment and its localization ms; the bench's F_reg and
    localizer times and speed ratios; each replayed track's RR."""
    out: dict[str, Any] = {"headline": dict(metrics["headline"])}
    out["recon"] = {t: {"full": {k: metrics["recon"][t]["full"][k] for k in RECON_HEADLINE
                                 if k in metrics["recon"][t]["full"]}} for t in VARIANT_ORDER}
    if "oracle" in metrics["recon"]:
        out["recon"]["oracle"] = {"full": {k: metrics["recon"]["oracle"]["full"][k] for k in ("psnr", "ssim")}}
    loc = metrics["localization"]
    out["localization"] = {m: {k: loc[m][k] for k in LOC_KEYS if loc[m][k] is not None or m != "map_centre"}
                           for m in shown_methods(loc)}  # map_centre: no heading, no time
    out["navigation"] = {m: {**{e: {"success": row[e]["success"]} for e in (*NAV_ENVIRONMENTS, "total")},
                             **({} if m == "map_centre" else {"loc_ms": row["loc_ms"]})}  # map_centre: no time
                         for m, row in metrics["navigation"].items() if isinstance(row, dict) and "total" in row}
    out["bench"] = {k: metrics["bench"][k] for k in HEADLINE_BENCH}
    if "replay" in metrics:
        out["replay"] = {env: {track: {"rr": t["rr"]} for track, t in entry.items() if track != "occupancy"}
                         for env, entry in metrics["replay"].items()}
    if "real_bag" in metrics:
        out["real_bag"] = {m: {k: metrics["real_bag"][m][k] for k in REAL_BAG_KEYS} for m in REAL_BAG_METHODS}
    if "real" in metrics:
        out["real"] = real_headline(metrics["real"])
    return out


def headline(metrics: dict[str, Any], proposed: str) -> dict[str, float | None]:
    """The four numbers to watch across experiments, all of the proposed model."""
    loc = metrics["localization"]["rnr_map_pp_pf"]
    return {"recon_full_psnr": metrics["recon"][proposed]["full"]["psnr"], "loc_rr_pf": loc["rr"],
            "nav_success": metrics["navigation"]["rnr_nav"]["total"]["success"], "loc_ms": loc["ms"]}


def collect(raw: dict[str, Any], proposed: str, paths: dict[str, str] | None = None) -> Report:
    """Check the parsed inputs (``raw[name]`` for recon, localization, navigation, bench; optional
    ``raw["replay"]`` and ``raw["stages"]`` = ``{stage: metrics}``) and nest them into the ``details.json`` layout."""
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
    common = common_frames_metrics(raw["localization"], paths["localization"], shown_methods(loc))
    if common:
        metrics["localization_common"] = common
    tuning = tuning_metrics(raw["navigation"], paths["navigation"])
    if tuning:
        metrics["navigation_tuning"] = tuning
    if raw.get("replay") is not None:
        metrics["replay"] = replay_metrics(raw["replay"], paths.get("replay", INPUTS["replay"][0]))
    if raw.get("real_bag") is not None:
        metrics["real_bag"] = real_bag_metrics(raw["real_bag"], paths.get("real_bag", INPUTS["real_bag"][0]))
    timed = dict(raw.get("stages", {}))
    if raw.get("real"):
        metrics["real"] = {scene: real_scene_metrics(data, f"{REAL_DIR}/{scene}.json")
                           for scene, data in raw["real"].items()}
        if real_seconds(metrics["real"]) is not None:
            timed.setdefault("eval_real", {"seconds": real_seconds(metrics["real"])})
    for name, (_, stage) in INPUTS.items():  # the top-level ``seconds`` of eval_localization, navigate, ...
        if isinstance(raw.get(name), dict) and stage not in timed and _seconds(raw[name].get("seconds")) is not None:
            timed[stage] = {"seconds": raw[name]["seconds"]}
    seconds = stage_seconds(timed)
    if seconds:
        metrics["stages"] = seconds
    metrics["headline"] = headline(metrics, proposed)
    return Report(metrics, proposed, notes, device)


def load_inputs(root: Path | str = ".", real_scenes: tuple[str, ...] | list[str] = ()) -> dict[str, Any]:
    """Parse every input under ``root``, and ``reports/real/<scene>.json`` of each of ``real_scenes`` (the names of
    ``data.real``); a missing file is a DataError naming it and its stage."""
    root = Path(root)
    raw = {name: read_json(root / path, stage) for name, (path, stage) in INPUTS.items()}
    raw["stages"] = {p.stem: read_json(p, p.stem) for p in sorted((root / STAGES_DIR).glob("*.json"))}
    if real_scenes:
        raw["real"] = {s: read_json(root / REAL_DIR / f"{s}.json", "eval_real") for s in real_scenes}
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
        lines += ["Params that differ from the defaults in `rnr/config/`:", "", "| param | default | this run |",
                  "|:--|:--|:--|"]
        lines += [f"| `{k}` | `{d!r}` | `{v!r}` |" for k, d, v in info.params_diff]
    else:
        lines.append("Every param has its default value (`rnr/config/`).")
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


def _figures(info: RunInfo, proposed: str = "true_true") -> str:
    captions = figure_captions(proposed)
    names = [n for n in info.figures if Path(n).stem in captions]  # what this run's stages wrote, nothing else
    if not names:
        return "No figure of the pipeline's stages was found under `reports/figures/`.\n"
    out = []
    for name in sorted(names, key=lambda n: list(captions).index(Path(n).stem)):
        caption = captions[Path(name).stem]
        out.append(f"**{caption}**\n\n![{caption}]({FIGURES_DIR}/{name})\n")
    return "\n".join(out)


def _untimed(stages: dict[str, Any]) -> list[str]:
    """The pipeline's stages without a time (matrix stages whose items all lack one as ``name_*``), but the
    report itself."""
    missing = [s for s in PIPELINE_STAGES if s not in stages and s != "report"]
    for prefix in ("train_autoencoder", "build_maps", "eval_recon"):
        items = [f"{prefix}_{t}" for t in VARIANT_ORDER]
        if all(i in missing for i in items):
            missing = [f"{prefix}_*" if m == items[0] else m for m in missing if m not in items[1:]]
    return missing


def _stage_times(metrics: dict[str, Any]) -> str:
    stages = metrics.get("stages", {})
    untimed = _untimed(stages)
    none = ("Stages that report no time: " + ", ".join(f"`{s}`" for s in untimed) + " (and this report stage). "
            if untimed else "Every stage but this report reports its time. ")
    if not stages:
        return f"No stage reported its run time. {none}\n"
    rows = ["| stage | seconds | minutes |", "|:--|--:|--:|"]
    rows += [f"| `{n}` | {s['seconds']:.1f} | {s['seconds'] / 60:.1f} |" for n, s in stages.items()]
    total = sum(s["seconds"] for s in stages.values())
    rows.append(f"| **sum** | **{total:.1f}** | **{total / 60:.1f}** |")
    summed = " `record_jackal`'s time is the sum of its drives' recording times." if "record_jackal" in stages else ""
    note = (f"Times as each stage measured itself; a stage restored from the cache keeps its old time.{summed} "
            f"{none}The sum covers the listed stages only.")
    return "\n".join(rows) + f"\n\n{note}\n"


def render_readme(report: Report, info: RunInfo) -> str:
    """``reports/README.md``: reading, claims, what was run, Tables I-III beside the paper, figures, stage times."""
    m = report.metrics
    data_sources = info.data
    parts = [
        "# Results\n",
        "Generated by the `report` stage (`python -m stages.report`) from the stages' metrics; do not edit. "
        "The headline numbers are in [`metrics.json`](metrics.json) (`dvc metrics show`, `dvc exp show`); every "
        "number of the tables below in [`details.json`](details.json), and everything the stages measured in their "
        "own JSON files (`reports/*.json`, `reports/stages/*.json`).\n",
        "## Reading\n", reading(m, report.proposed, info.profile, data_sources),
        "### The paper's claims, checked\n", targets_markdown(targets(m, report.proposed)),
        "## What was run\n", _what_was_run(report, info),
        "## Table I: rendering quality (Weight x PE)\n",
        table_markdown({"recon": m["recon"]}, info.lpips_reason),
        "How much the renders owe to the map:\n", map_contribution_markdown({"recon": m["recon"]})
        if all("map_gain_db" in m["recon"][t]["full"] for t in VARIANT_ORDER) else "",
        *(("Against each frame's mean colour (the oracle) and the sensor's depth:\n",
           baseline_markdown({"recon": m["recon"]})) if "oracle" in m["recon"] else ()),
        "## Table II: localization\n",
        localization_markdown(m["localization"], report.loc_notes, m.get("localization_common")),
        *(("How the failed frames are wrong:\n", failure_headings_markdown(m["localization_failures"]))
          if "localization_failures" in m else ()),
        *(("RNR-Map++ against RNR-Map, frame by frame:\n", paired_markdown(m["localization_paired"]))
          if "localization_paired" in m else ()),
        *(("Where the distance error comes from:\n", error_breakdown_markdown(m["localization_breakdown"]))
          if "localization_breakdown" in m else ()),
        "## Table III: navigation\n", navigation_markdown(m["navigation"], m.get("navigation_tuning")),
        *(("## Replay of the recorded Jackal drives\n", replay_markdown(m["replay"])) if "replay" in m else ()),
        *(("## A real robot's log (ROS 2 bag)\n", real_bag_markdown(m["real_bag"]))
          if "real_bag" in m else ()),
        *(("## Real scenes: Tables I and II\n", real_markdown(m["real"], info.figures, info.lpips_reason))
          if "real" in m else ()),
        "## Run times of the components\n", bench_markdown(m["bench"], report.bench_device),
        "## Figures\n", _figures(info, report.proposed),
        "## Stage times\n", _stage_times(m),
    ]
    return "\n".join(p for p in parts if p)


def write_report(report: Report, info: RunInfo, out_dir: Path | str) -> list[Path]:
    """Write ``metrics.json`` (the headline numbers), ``details.json`` (all the checked numbers), ``README.md``,
    ``tables/{localization,navigation,bench}.{md,tex}`` and (with a replay, a real robot log) ``tables/replay.md``,
    ``tables/real_bag.md`` atomically."""
    out_dir = Path(out_dir)
    m = report.metrics
    files = {
        "tables/localization.md": localization_markdown(m["localization"], report.loc_notes,
                                                        m.get("localization_common")),
        "tables/localization.tex": localization_latex(m["localization"], m.get("localization_common")),
        "tables/navigation.md": navigation_markdown(m["navigation"], m.get("navigation_tuning")),
        "tables/navigation.tex": navigation_latex(m["navigation"]),
        "tables/bench.md": bench_markdown(m["bench"], report.bench_device),
        "tables/bench.tex": bench_latex(m["bench"]),
        "README.md": render_readme(report, info),
    }
    if "replay" in m:
        files["tables/replay.md"] = replay_markdown(m["replay"])
    if "real_bag" in m:
        files["tables/real_bag.md"] = real_bag_markdown(m["real_bag"])
    written = []
    for name, text in files.items():
        atomic_write_text(out_dir / name, text)
        written.append(out_dir / name)
    atomic_write_json(out_dir / DETAILS_FILE, m)
    atomic_write_json(out_dir / METRICS_FILE, headline_metrics(m))
    written += [out_dir / DETAILS_FILE, out_dir / METRICS_FILE]
    return written


def figures_in(out_dir: Path | str, real_scenes: tuple[str, ...] | list[str] = ()) -> list[str]:
    """The names of the pipeline's figures (:func:`figure_captions`, and those of ``real_scenes``:
    :func:`rnr.reporting.real_table.real_figure_captions`) under ``<out_dir>/figures``, in the pipeline's order;
    PNGs that no stage writes (the scripts' studies) are left out."""
    folder = Path(out_dir) / FIGURES_DIR
    stems = [*figure_captions(), *real_figure_captions(real_scenes)]
    return [f"{stem}.png" for stem in stems if (folder / f"{stem}.png").is_file()]


def render_from_metrics(metrics: dict[str, Any], out_dir: Path | str, proposed: str = "true_true",
                        info: RunInfo | None = None) -> Report:
    """Check a metrics dict in the ``details.json`` layout (that of a ``metrics.json`` from before the headline-only
    one too; ``headline`` / ``replay`` / ``stages`` optional) and write the report from it into ``out_dir``; returns
    the checked report."""
    missing = [k for k in ("recon", "localization", "navigation", "bench") if k not in metrics]
    if missing:
        raise DataError(f"metrics: missing section(s) {', '.join(missing)}")
    recon = metrics["recon"]
    if isinstance(recon, dict) and any(isinstance(v, dict) and "full" in v and "seen" not in v for v in recon.values()):
        raise DataError(f"metrics: this is the headline-only {METRICS_FILE}; render from the {DETAILS_FILE} the "
                        f"report stage writes beside it")
    raw = {k: {k: metrics[k]} for k in ("recon", "localization", "navigation", "bench")}
    raw["stages"] = metrics.get("stages", {})
    if "localization_failures" in metrics:
        raw["localization"]["failure_headings"] = metrics["localization_failures"]
    if "localization_paired" in metrics:
        raw["localization"]["paired"] = metrics["localization_paired"]
    if "localization_breakdown" in metrics:
        raw["localization"]["error_breakdown"] = metrics["localization_breakdown"]
    if "localization_common" in metrics:
        raw["localization"]["common_frames"] = metrics["localization_common"]
    if "navigation_tuning" in metrics:
        raw["navigation"]["goal_check_tuning"] = metrics["navigation_tuning"]
    if "replay" in metrics:
        raw["replay"] = {"replay": metrics["replay"]}
    if "real" in metrics:
        raw["real"] = metrics["real"]
    if "real_bag" in metrics:
        rb = dict(metrics["real_bag"])
        log = rb.pop("log", None)
        raw["real_bag"] = {"real_bag": rb} | ({} if log is None else {"log": log})
    report = collect(raw, proposed, paths={k: f"metrics[{k!r}]" for k in INPUTS})
    info = info or RunInfo(figures=figures_in(out_dir))
    write_report(report, info, out_dir)
    return report
