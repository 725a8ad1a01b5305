"""Where a method's Table II error comes from: its per-frame tracks split into start-up, steady state and failures.

``eval_localization`` writes every method's per-frame errors to ``data/localization/tracks.npz`` (keys
``<scene>/<method>/<array>``, arrays as :func:`rnr.evaluation.localization.records_to_arrays` makes them).
e_dist is a mean over all frames, so a few frames metres off (a filter not yet converged, a lost track)
can outweigh hundreds of good ones; this module says how much of the mean each part holds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rnr.evaluation.localization import LABELS


def load_tracks(path: Path) -> dict[str, dict[str, dict[str, np.ndarray]]]:
    """``tracks.npz`` as scene -> method -> array name -> array (e.g. ``e_dist`` [T])."""
    out: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    with np.load(path) as npz:
        for key in npz.files:
            parts = key.split("/")
            if len(parts) != 3:
                raise ValueError(f"{path}: key {key!r} is not <scene>/<method>/<array>")
            scene, method, array = parts
            out.setdefault(scene, {}).setdefault(method, {})[array] = npz[key]
    return out


def failure_runs(failed: np.ndarray) -> list[tuple[int, int]]:
    """(first index, length) of every run of consecutive True values in ``failed`` [T] (bool)."""
    runs, start = [], None
    for i, f in enumerate(failed.tolist() + [False]):
        if f and start is None:
            start = i
        elif not f and start is not None:
            runs.append((start, i - start))
            start = None
    return runs


def error_breakdown(e_dist_by_scene: dict[str, np.ndarray], success_m: float, warmup: int) -> dict:
    """Split the frames' distance errors (scene -> e_dist [T], in sequence order) into parts.

    ``warmup``: the first frames of every sequence, counted as start-up.  Returns the overall mean
    (``e_dist``, Table II's), ``rr``, the mean over the localized frames (e_dist < ``success_m``), the share
    of the summed error that the failed frames hold, the start-up and steady-state parts (frames, failures,
    mean error, RR), the runs of consecutive failures (how many start in the start-up, the longest), and per
    scene its failures and the frame from which it never fails again (``settled_from``; None if its last
    frame fails)."""
    if not e_dist_by_scene:
        raise ValueError("error_breakdown: no scenes")
    if warmup < 0:
        raise ValueError(f"error_breakdown: warmup must be >= 0, got {warmup}")
    e = np.concatenate([np.asarray(v, dtype=np.float64) for v in e_dist_by_scene.values()])
    if e.size == 0 or not np.isfinite(e).all():
        raise ValueError("error_breakdown: the tracks hold no frames or non-finite errors")
    failed = e >= success_m
    early = np.concatenate([np.arange(len(v)) < warmup for v in e_dist_by_scene.values()])

    def part(mask: np.ndarray) -> dict:
        n = int(mask.sum())
        return {"frames": n, "failures": int((failed & mask).sum()),
                "e_dist": float(e[mask].mean()) if n else None,
                "rr": float((~failed[mask]).mean()) if n else None}

    scenes, runs = {}, []
    for name, v in e_dist_by_scene.items():
        f = np.asarray(v, dtype=np.float64) >= success_m
        scene_runs = failure_runs(f)
        runs += scene_runs
        settled = 0 if not f.any() else (None if f[-1] else int(np.flatnonzero(f)[-1]) + 1)
        scenes[name] = {"frames": int(len(f)), "failures": int(f.sum()), "settled_from": settled,
                        "e_dist": float(np.mean(v)), "longest_failure_run": max((n for _, n in scene_runs), default=0)}
    return {"frames": int(e.size), "e_dist": float(e.mean()), "e_dist_median": float(np.median(e)),
            "rr": float((~failed).mean()), "failures": int(failed.sum()),
            "e_dist_localized": float(e[~failed].mean()) if (~failed).any() else None,
            "failure_share_of_error": float(e[failed].sum() / e.sum()) if e.sum() > 0 else 0.0,
            "start_up": part(early), "steady": part(~early),
            "failure_runs": len(runs), "failure_runs_in_start_up": sum(1 for s, _ in runs if s < warmup),
            "longest_failure_run": max((n for _, n in runs), default=0), "scenes": scenes}


def method_breakdowns(tracks: dict[str, dict[str, dict[str, np.ndarray]]], methods: tuple[str, ...],
                      success_m: float, warmup: int) -> dict[str, dict]:
    """:func:`error_breakdown` of each of ``methods`` over every scene that has its track."""
    out = {}
    for method in methods:
        by_scene = {scene: m[method]["e_dist"] for scene, m in tracks.items() if method in m}
        if by_scene:
            out[method] = error_breakdown(by_scene, success_m, warmup)
    return out


def _f(x, digits=3) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def _pct(x) -> str:
    return "n/a" if x is None else f"{100 * x:.1f} %"


def breakdown_markdown(out: dict[str, dict], warmup: int, success_m: float) -> str:
    """A markdown table of :func:`method_breakdowns`: one row per method (overall, start-up, steady state, failures)."""
    head = (f"| method | frames | e_dist [m] | RR | e_dist localized [m] | failures' share of e_dist | "
            f"first {warmup}: failures / e_dist | after: failures / e_dist / RR | failure runs (in start-up) | "
            "longest run |")
    lines = [head, "|---" * (head.count("|") - 1) + "|"]
    for method, b in out.items():
        s, t = b["start_up"], b["steady"]
        lines.append(f"| {LABELS.get(method, method)} | {b['frames']} | {_f(b['e_dist'])} | {_pct(b['rr'])} | "
                     f"{_f(b['e_dist_localized'])} | {100 * b['failure_share_of_error']:.0f} % | "
                     f"{s['failures']} / {_f(s['e_dist'])} | {t['failures']} / {_f(t['e_dist'])} / "
                     f"{_pct(t['rr'])} | "
                     f"{b['failure_runs']} ({b['failure_runs_in_start_up']}) | {b['longest_failure_run']} |")
    lines.append(f"\nFailure: e_dist >= {success_m} m. Start-up: the first {warmup} frames of each sequence.")
    return "\n".join(lines)
