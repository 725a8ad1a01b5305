"""The replay of a real robot's log (``reports/real_bag.json``, stage ``replay_real_bag``): checked metrics and a
Markdown table.

Per Table II method (:data:`METHODS`): e_dist [m], e_ori [deg], RR (fraction of the localized frames within
``eval_localization.success_m``) and the median time per frame [ms], on the frames after the log's mapping part,
with the bag's own wheel odometry.  The paper has no such table; this project's bar is RR >= :data:`RR_TARGET`
with the particle filter.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rnr.reporting.inputs import fmt, mapping, number, section
from rnr.reporting.localization_table import METHOD_LABELS

METHODS = ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf")
"""Table II's correlation rows, in the paper's order."""
KEYS = ("e_dist", "e_ori", "rr", "ms")
HEADLINE_KEYS = ("rr", "e_dist", "e_ori")
"""What ``metrics.json`` holds per method (``real_bag.<method>.<key>``)."""
RR_TARGET = 0.9
"""The bar on the real log: RR of RNR-Map++ w/ PF at least this."""
_BOUNDS = {"e_dist": (0.0, None), "e_ori": (0.0, 180.0), "rr": (0.0, 1.0), "ms": (0.0, None)}
_LOG_COUNTS = ("frames", "mapping_frames", "map_frames", "localized_frames")


def real_bag_metrics(data: Any, path: Path | str) -> dict[str, Any]:
    """Checked ``{method: {e_dist, e_ori, rr, ms, frames}, "log": {frames, mapping_frames, map_frames,
    localized_frames, odometry_alone: {e_dist, rr}}}`` from ``real_bag.json``."""
    bag = section(data, "real_bag", path)
    out: dict[str, Any] = {}
    for method in METHODS:
        entry = mapping(bag, method, path, "real_bag")
        out[method] = {k: number(entry, k, path, f"real_bag.{method}", lo=_BOUNDS[k][0], hi=_BOUNDS[k][1])
                       for k in KEYS}
        out[method]["frames"] = int(number(entry, "frames", path, f"real_bag.{method}", lo=1.0))
    if isinstance(data, dict) and "log" in data:
        log = mapping(data, "log", path, "real_bag.json")
        alone = mapping(log, "odometry_alone", path, "log")
        out["log"] = {k: int(number(log, k, path, "log", lo=0.0)) for k in _LOG_COUNTS}
        out["log"]["odometry_alone"] = {"e_dist": number(alone, "e_dist", path, "log.odometry_alone", lo=0.0),
                                        "rr": number(alone, "rr", path, "log.odometry_alone", lo=0.0, hi=1.0)}
    return out


def real_bag_markdown(bag: dict[str, Any]) -> str:
    """One row per method, then what was mapped and localized, and the bar."""
    rows = ["| method | e_dist [m] | e_ori [deg] | RR [%] | ms / frame |", "|:--|--:|--:|--:|--:|"]
    for m in METHODS:
        r = bag[m]
        rows.append(f"| {METHOD_LABELS[m]} | {fmt(r['e_dist'], 3)} | {fmt(r['e_ori'], 1)} | {fmt(r['rr'], 1, 100)} | "
                    f"{fmt(r['ms'], 1)} |")
    note = ("A real robot's log replayed from the bag alone (`replay_real_bag`; the pipeline's is the HoloLens "
            "office, a real test scene never trained on, written as a robot's ROS 2 bag by `record_real_bag`): the "
            "maps come from the log's first part, gravity estimated from its depth; the rest is localized as one "
            "sequence with the bag's wheel odometry (the pipeline's drift and noise: `real_bag.record`), scored "
            "against the bag's reference poses. This project's bar: "
            f"{METHOD_LABELS['rnr_map_pp_pf']} RR ≥ {100 * RR_TARGET:.0f} % (checked with the paper's claims above).")
    log = bag.get("log")
    if log is not None:
        alone = log["odometry_alone"]
        note += (f" {log['frames']} frames: {log['mapping_frames']} mapping ({log['map_frames']} of them in the maps), "
                 f"{log['localized_frames']} localized. The odometry alone, started at the true first pose (which no "
                 f"method is given), stays within the RR radius on {fmt(alone['rr'], 1, 100)} % of them "
                 f"(e_dist {fmt(alone['e_dist'], 3)} m).")
    return "\n".join(rows) + f"\n\n{note}\n"
