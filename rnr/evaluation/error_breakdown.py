"""Where a method's Table II error comes from: start-up failures, lost tracks and the localized frames.

e_dist is a mean over all frames, so a few frames metres off can outweigh hundreds of good ones.  A
*failure* is a frame with e_dist >= ``success_m`` (RR's threshold).  Failures come in runs of
consecutive frames; a run that begins at a sequence's first frame is the **start-up** (the method has
not localized yet: for a filter, the first heatmaps' wrong modes); every other run is a **lost** track
(it had localized, then left).  A filter's failures while it reports itself converged (its particle
spread below ``particle_filter.converged_m``) are **confident** failures: it settled on a wrong mode.

``eval_localization`` puts :func:`method_breakdowns` of its records into ``reports/localization.json``
(``error_breakdown``) and writes the per-frame tracks (``e_dist``, ``converged``, ...) to
``data/localization/tracks.npz``, from which ``scripts/loc_breakdown.py`` recomputes it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

BREAKDOWN_KEYS = ("frames", "e_dist", "e_dist_median", "rr", "failures", "e_dist_localized", "failure_share_of_error",
                  "start_up_failures", "start_up_share_of_error", "e_dist_after_start_up", "rr_after_start_up",
                  "lost_failures", "lost_runs", "longest_run", "confident_failures")
"""The numbers of one method's breakdown (:func:`error_breakdown`); ``confident_failures`` is None for a
method that never reports convergence (correlation alone)."""


def load_tracks(path: Path) -> dict[str, dict[str, dict[str, np.ndarray]]]:
    """``tracks.npz`` (keys ``<scene>/<method>/<array>``) as scene -> method -> array name -> array."""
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
    for i, f in enumerate(np.asarray(failed, dtype=bool).tolist() + [False]):
        if f and start is None:
            start = i
        elif not f and start is not None:
            runs.append((start, i - start))
            start = None
    return runs


def error_breakdown(sequences: dict[str, dict[str, np.ndarray]], success_m: float) -> dict:
    """The parts of one method's errors over its sequences (scene -> ``{"e_dist": [T], "converged": [T]}``, the
    frames in sequence order; ``converged`` optional).  Returns the :data:`BREAKDOWN_KEYS` (frames, the mean,
    median, RR, the mean over the localized frames, the failures' share of the summed error, the start-up
    failures and their share, e_dist and RR without them, the lost failures and their runs, the longest run,
    the confident failures) and ``scenes``: per scene its frames, failures, start-up frames and longest run."""
    if not sequences:
        raise ValueError("error_breakdown: no sequences")
    e_parts, start_parts, conf_parts, scenes = [], [], [], {}
    lost_runs, longest, reports_convergence = 0, 0, False
    for name, arrays in sequences.items():
        e = np.asarray(arrays["e_dist"], dtype=np.float64)
        if e.size == 0 or not np.isfinite(e).all():
            raise ValueError(f"error_breakdown: scene {name!r} has no frames or non-finite errors")
        failed = e >= success_m
        runs = failure_runs(failed)
        start_up = np.zeros(e.size, dtype=bool)
        if runs and runs[0][0] == 0:
            start_up[:runs[0][1]] = True
        converged = np.asarray(arrays.get("converged", np.zeros(e.size)), dtype=bool)
        if converged.shape != e.shape:
            raise ValueError(f"error_breakdown: scene {name!r}: {converged.size} converged flags, {e.size} frames")
        reports_convergence |= bool(converged.any())
        lost_runs += len(runs) - int(start_up.any())
        longest = max(longest, max((n for _, n in runs), default=0))
        e_parts.append(e)
        start_parts.append(start_up)
        conf_parts.append(failed & converged)
        scenes[name] = {"frames": int(e.size), "failures": int(failed.sum()), "start_up_frames": int(start_up.sum()),
                        "longest_run": max((n for _, n in runs), default=0), "e_dist": float(e.mean())}
    e, start_up, confident = np.concatenate(e_parts), np.concatenate(start_parts), np.concatenate(conf_parts)
    failed, total = e >= success_m, float(e.sum())
    after = ~start_up
    return {"frames": int(e.size), "e_dist": float(e.mean()), "e_dist_median": float(np.median(e)),
            "rr": float((~failed).mean()), "failures": int(failed.sum()),
            "e_dist_localized": float(e[~failed].mean()) if (~failed).any() else None,
            "failure_share_of_error": float(e[failed].sum() / total) if total > 0 else 0.0,
            "start_up_failures": int(start_up.sum()),
            "start_up_share_of_error": float(e[start_up].sum() / total) if total > 0 else 0.0,
            "e_dist_after_start_up": float(e[after].mean()) if after.any() else None,
            "rr_after_start_up": float((~failed[after]).mean()) if after.any() else None,
            "lost_failures": int((failed & after).sum()), "lost_runs": int(lost_runs), "longest_run": int(longest),
            "confident_failures": int(confident.sum()) if reports_convergence else None,
            "scenes": scenes}


def method_breakdowns(tracks: dict[str, dict[str, dict[str, np.ndarray]]], methods: tuple[str, ...],
                      success_m: float) -> dict[str, dict]:
    """:func:`error_breakdown` of each of ``methods`` over every scene of ``tracks`` (scene -> method -> arrays)
    that has its track; methods with no track are left out."""
    out = {}
    for method in methods:
        sequences = {scene: m[method] for scene, m in tracks.items() if method in m}
        if sequences:
            out[method] = error_breakdown(sequences, success_m)
    return out
