"""Table II on the frames every method ran on (``reports/localization.json``'s ``common_frames``, written by
:func:`rnr.evaluation.common_frames.common_frames_block`): the checked block and the caption naming its frames.

Schema::

    {"common_frames": {"frame_set": "the first 20 frames of each of ...",   # names the frames, for the caption
                       "frames": int,             # the common frames, all scenes
                       "sequence_frames": int,    # the full evaluation sequences' frames, all scenes
                       "methods": {"<method>": {"e_dist", "e_ori" | null, "rr", "ms" | null,
                                                "frames",        # = the block's frames
                                                "frames_run"}}}} # the frames the method ran on in all

Every row of Table II must be there; ``rnr_map_optim`` (RNR-Map w/ Optim., run beside them) becomes a row of
the common frames only.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rnr.errors import DataError
from rnr.reporting.inputs import mapping, number, numeric_extras

COMMON_ONLY = ("rnr_map_optim",)
"""Rows shown on the common frames only (not rows of ``localization.json``'s table)."""
_BOUNDS = {"e_dist": (0.0, None, False), "e_ori": (0.0, 180.0, True), "rr": (0.0, 1.0, False),
           "ms": (0.0, None, True)}


def common_frames_metrics(data: Any, path: Path | str, methods: Sequence[str]) -> dict[str, Any] | None:
    """The checked optional ``common_frames`` block (None when absent): ``frame_set``, ``frames``,
    ``sequence_frames`` and per method its e_dist, e_ori, rr, ms, frames and frames_run; each of ``methods`` (the
    table's rows) must be there, and of the others only :data:`COMMON_ONLY` is kept."""
    if not isinstance(data, dict) or "common_frames" not in data:
        return None
    block = mapping(data, "common_frames", path, "localization.json")
    where = "common_frames"
    if not isinstance(block.get("frame_set"), str) or not block["frame_set"]:
        raise DataError(f"{path}: `{where}.frame_set` must name the frames (a string)")
    sequence = int(number(block, "sequence_frames", path, where, lo=1))
    frames = int(number(block, "frames", path, where, lo=1, hi=sequence))
    rows = mapping(block, "methods", path, where)
    out: dict[str, Any] = {"frame_set": block["frame_set"], "frames": frames, "sequence_frames": sequence,
                           "methods": {}}
    for method in (*methods, *(m for m in COMMON_ONLY if m in rows)):
        entry = mapping(rows, method, path, f"{where}.methods")
        at = f"{where}.methods.{method}"
        row = {k: number(entry, k, path, at, nullable=null, lo=lo, hi=hi) for k, (lo, hi, null) in _BOUNDS.items()}
        if number(entry, "frames", path, at) != frames:
            raise DataError(f"{path}: `{at}.frames` = {entry['frames']} is not the block's {frames} common frames")
        row["frames"] = frames
        row["frames_run"] = int(number(entry, "frames_run", path, at, lo=frames, hi=sequence))
        row.update(numeric_extras(entry, set(row)))
        out["methods"][method] = row
    return out


def grouped(common: dict[str, Any] | None) -> bool:
    """Whether Table II shows the common frames as a column group of their own (some row ran on fewer frames)."""
    return common is not None and common["frames"] < common["sequence_frames"]


def partial(common: dict[str, Any] | None, method: str) -> bool:
    """Whether ``method`` ran on fewer frames than the full sequences (its full-sequence cells are then –)."""
    return grouped(common) and common["methods"][method]["frames_run"] < common["sequence_frames"]


def common_caption(common: dict[str, Any]) -> str:
    """The sentence under Table II that names both frame sets."""
    if not grouped(common):
        return f"Every method ran on every frame: {common['frame_set']} ({common['frames']} frames).\n"
    return (f"Full sequences: each method on every frame of the evaluation sequences ({common['sequence_frames']} "
            f"frames); – where a method ran on fewer (the rendering baselines: "
            f"`eval_localization.baseline_max_frames`). On the {common['frames']} frames every method ran on: "
            f"{common['frame_set']}, every row's errors at those frames, taken from the same runs (the filters' "
            f"from their passes over the whole sequences). Compare rows within a column group only. Time: the "
            f"median per frame over the frames a method ran on.\n")
