"""The replay of the recorded Jackal drives (``reports/replay.json``, stage ``replay_jackal``): checked
metrics and a Markdown table.

Per environment, each replayed track (the drive's frames through a localizer with the drive's own wheel
odometry) gives e_dist [m], e_ori [deg], RR (fraction of frames within ``eval_localization.success_m``) and the
median time per frame [ms]; the mapping drive's occupancy map is scored against the simulator's ground truth.
The paper has no such table: its Jackal runs are Table III's episodes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rnr.errors import DataError
from rnr.reporting.inputs import fmt, mapping, number, section

ENVIRONMENTS = ("laboratory", "corridor")
TRACKS = ("localization_pf", "localization_correlation")
OPTIONAL_TRACKS = ("localization_nav",)  # a row when replay.json has it
TRACK_LABELS = {"localization_correlation": "RNR-Map++ (correlation alone)",
                "localization_pf": "RNR-Map++ w/ PF",
                "localization_nav": "RNR-Nav + goal check (start check, depth on the occupancy map)"}
TRACK_METRICS = ("e_dist", "e_ori", "rr", "ms")
OCCUPANCY_METRICS = ("obstacle_recall", "free_precision", "free_coverage")


def _start_checks(entry: dict[str, Any], path: Path | str, where: str) -> dict[str, int]:
    """``{"start_checks": n}`` plus ``start_found_frame`` (the drive frame of the first found start), from
    the track's list of start-check events (none: no key), or from those two numbers (metrics.json's form)."""
    events = entry.get("start_checks")
    if events is None:
        return {}
    if isinstance(events, int) and not isinstance(events, bool):
        out = {"start_checks": int(number(entry, "start_checks", path, where, lo=0.0))}
        if "start_found_frame" in entry:
            out["start_found_frame"] = int(number(entry, "start_found_frame", path, where, lo=0.0))
        return out
    if not isinstance(events, list) or not all(isinstance(e, dict) and isinstance(e.get("found"), bool)
                                               for e in events):
        raise DataError(f"{path}: `{where}.start_checks` must be a list of events with a boolean `found`")
    out = {"start_checks": len(events)}
    found = [e for e in events if e["found"]]
    if found:
        frame = found[0].get("frame")
        if isinstance(frame, bool) or not isinstance(frame, int):
            raise DataError(f"{path}: `{where}.start_checks` has a found event without an integer `frame`")
        out["start_found_frame"] = frame
    return out


def replay_metrics(data: Any, path: Path | str) -> dict[str, Any]:
    """Checked ``{env: {track: {e_dist, e_ori, rr, ms, frames[, start_checks, start_found_frame]}, occupancy:
    {obstacle_recall, free_precision, free_coverage}}}`` from ``replay.json``."""
    replay = section(data, "replay", path)
    out: dict[str, Any] = {}
    for env in ENVIRONMENTS:
        entry = mapping(replay, env, path, "replay")
        row: dict[str, Any] = {}
        for track in (*TRACKS, *(t for t in OPTIONAL_TRACKS if t in entry)):
            where = f"replay.{env}.{track}"
            t = mapping(entry, track, path, f"replay.{env}")
            row[track] = {"e_dist": number(t, "e_dist", path, where, lo=0.0),
                          "e_ori": number(t, "e_ori", path, where, lo=0.0, hi=180.0),
                          "rr": number(t, "rr", path, where, lo=0.0, hi=1.0),
                          "ms": number(t, "ms", path, where, lo=0.0)}
            if "frames" in t:
                row[track]["frames"] = int(number(t, "frames", path, where, lo=1.0))
            row[track] |= _start_checks(t, path, where)
        occ = mapping(entry, "occupancy", path, f"replay.{env}")
        row["occupancy"] = {k: number(occ, k, path, f"replay.{env}.occupancy", lo=0.0, hi=1.0, nullable=True)
                            for k in OCCUPANCY_METRICS}
        out[env] = row
    return out


def _start(track: dict[str, Any]) -> str:
    if "start_checks" not in track:
        return "–"
    if "start_found_frame" in track:
        return f"found at frame {track['start_found_frame']} ({track['start_checks']} check(s))"
    return f"not found ({track['start_checks']} check(s))"


def replay_markdown(replay: dict[str, Any]) -> str:
    """The replayed drives: one row per environment and track, then the occupancy maps' agreement."""
    rows = ["| environment | track | e_dist [m] | e_ori [deg] | RR [%] | ms / frame | start |",
            "|:--|:--|--:|--:|--:|--:|:--|"]
    for env in ENVIRONMENTS:
        for track in (*TRACKS, *OPTIONAL_TRACKS):
            t = replay[env].get(track)
            if t is None:
                continue
            rows.append(f"| {env.capitalize()} | {TRACK_LABELS[track]} | {fmt(t['e_dist'], 3)} | "
                        f"{fmt(t['e_ori'], 1)} | {fmt(t['rr'], 1, 100)} | {fmt(t['ms'], 1)} | {_start(t)} |")
    occ = ["| environment | obstacle recall | free precision | free coverage |", "|:--|--:|--:|--:|"]
    for env in ENVIRONMENTS:
        o = replay[env]["occupancy"]
        occ.append(f"| {env.capitalize()} | " + " | ".join(fmt(o[k], 3) for k in OCCUPANCY_METRICS) + " |")
    note = ("Each recorded drive (another route than the mapping drive) replayed frame by frame with its wheel "
            "odometry on the maps built from the mapping bag; errors against the recorded reference poses, "
            "RR = frames within `eval_localization.success_m`. Without a start check the filter starts from the "
            "first frame's heatmap.")
    return "\n".join(rows) + f"\n\n{note}\n\nThe mapping drives' occupancy maps against the simulator's " \
        "ground truth (cells both know):\n\n" + "\n".join(occ) + "\n"
