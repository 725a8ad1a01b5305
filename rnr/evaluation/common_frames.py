"""Table II on the frames every method ran on: the rows compared on one frame set.

The rendering baselines (Loc-NeRF, RNR-Map w/ Optim.) run on the first ``eval_localization.baseline_max_frames``
frames of each scene's evaluation sequence, the other rows on all of them.  Numbers over different frames do not
compare, so :func:`common_frames_block` summarises every method on the frames of each scene that every method has
a record of, taken from the records of its own run (no extra runs: a filter's error at a frame is the one its
pass over the whole sequence made there).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rnr.evaluation.localization import FrameRecord, summarise

Records = dict[str, list[FrameRecord]]
"""One scene's records, by method."""


def common_frames(records: Records, methods: Sequence[str]) -> list[int]:
    """The frame indices (in the order of the first method's sequence) that every one of ``methods`` ran on."""
    shared = set.intersection(*({r.frame for r in records[m]} for m in methods))
    return [r.frame for r in records[methods[0]] if r.frame in shared]


def on_frames(records: list[FrameRecord], frames: list[int]) -> list[FrameRecord]:
    """The records of ``frames``, in ``frames``' order (ValueError naming a frame the method did not run on)."""
    by_frame = {r.frame: r for r in records}
    missing = [f for f in frames if f not in by_frame]
    if missing:
        raise ValueError(f"on_frames: no record of frames {missing}")
    return [by_frame[f] for f in frames]


def describe_frame_set(sequences: dict[str, list[int]], common: dict[str, list[int]], stride: int) -> str:
    """Names the common frame set for the table's caption: which frames of the scenes' evaluation sequences
    (``sequences``: scene -> its sequence's frame indices; ``common``: scene -> the shared ones) it holds."""
    many = len(sequences) > 1
    where = (f"the {len(sequences)} test scenes' evaluation sequences" if many
             else "the test scene's evaluation sequence") + f" (frame stride {stride})"
    if all(common[s] == sequences[s] for s in sequences):
        return f"every frame of {where}"
    if all(common[s] == sequences[s][:len(common[s])] for s in sequences):
        counts = sorted({len(c) for c in common.values()})
        first = f"{counts[0]}-{counts[-1]} frames" if len(counts) > 1 else (
            "frame" if counts == [1] else f"{counts[0]} frames")
        return f"the first {first} of {'each of ' if many else ''}{where}"
    return f"the {sum(len(c) for c in common.values())} frames of {where} that every method ran on"


def common_frames_block(scenes: dict[str, Records], methods: Sequence[str], success_m: float,
                        stride: int) -> dict[str, Any]:
    """``reports/localization.json``'s ``common_frames``: the frame set named (``frame_set``), its size
    (``frames``) beside the full sequences' (``sequence_frames``), and every method of ``methods`` summarised
    on it (:func:`rnr.evaluation.localization.summarise`) with ``frames_run``, the frames it ran on in all."""
    methods = tuple(methods)
    common = {name: common_frames(recs, methods) for name, recs in scenes.items()}
    sequences = {name: max(([r.frame for r in recs[m]] for m in methods), key=len) for name, recs in scenes.items()}
    rows = {}
    for m in methods:
        subset = [r for name, recs in scenes.items() for r in on_frames(recs[m], common[name])]
        rows[m] = summarise(subset, success_m) | {"frames_run": sum(len(recs[m]) for recs in scenes.values())}
    return {"frame_set": describe_frame_set(sequences, common, stride),
            "frames": sum(len(c) for c in common.values()),
            "sequence_frames": sum(len(s) for s in sequences.values()), "methods": rows}
