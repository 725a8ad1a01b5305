"""Localization evaluation (Table II): run a ``Localizer`` over a test scene's Full frames as a sequence.

Odometry between consecutive evaluated frames is the relative ground-truth planar pose
(``rnr.localization.pose.body_delta``) plus Gaussian noise (``localization.odometry_noise_xy`` m and
``odometry_noise_yaw_deg`` per frame), as the paper adds noise to relative poses.  The noise of a
scene is drawn once from the seed and the scene's index, so every method sees the same odometry.
The known part of each pose (camera height, pitch, roll) is taken from the ground truth.

Metrics (the paper's): e_dist the mean distance error (m), e_ori the mean absolute orientation
error (degrees), RR the share of frames with e_dist < ``eval_localization.success_m`` (0.5 m), and the
median wall time per frame (ms).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rnr.data.store import SceneFrames
from rnr.localization.api import Estimate, Localizer
from rnr.localization.pose import angle_error_deg, body_delta, camera_tilt, planar_pose
from rnr.mapping.fusion import GlobalMap


@dataclass
class FrameRecord:
    """One evaluated frame: index into the scene, estimate and truth (x, y, alpha), errors, time."""

    frame: int
    estimate: np.ndarray
    truth: np.ndarray
    e_dist: float
    e_ori: float
    ms: float
    predict_only: bool
    converged: bool
    read_outs: dict[str, FrameRecord] = field(default_factory=dict)
    """The same frame read out otherwise (see :func:`run_sequence`), by name."""


def evaluation_frames(scene: SceneFrames, stride: int, max_frames: int = 0) -> np.ndarray:
    """The Full frames of ``scene``: every ``stride``-th frame, at most ``max_frames`` (0 = all)."""
    frames = np.arange(0, len(scene), stride)
    return frames[:max_frames] if max_frames > 0 else frames


def noisy_odometry(truth: np.ndarray, noise_xy: float, noise_yaw_deg: float, rng: np.random.Generator) -> np.ndarray:
    """Body-frame odometry between consecutive planar poses ``truth`` [T, 3] plus Gaussian noise -> [T, 3].

    Row 0 is NaN (no odometry before the first frame)."""
    odo = np.full_like(truth, np.nan)
    if len(truth) > 1:
        delta = body_delta(truth[:-1], truth[1:])
        noise = rng.normal(size=delta.shape) * np.array([noise_xy, noise_xy, math.radians(noise_yaw_deg)])
        odo[1:] = delta + noise
    return odo


def _record(frame: int, est: Estimate, truth: np.ndarray, ms: float, predict_only: bool) -> FrameRecord:
    xya = est.xya
    return FrameRecord(frame=int(frame), estimate=xya, truth=truth, e_dist=float(np.hypot(*(xya[:2] - truth[:2]))),
                       e_ori=float(angle_error_deg(xya[2], truth[2])), ms=float(ms), predict_only=bool(predict_only),
                       converged=bool(est.converged))


def run_sequence(localizer: Localizer, scene: SceneFrames, frames: np.ndarray, odometry: np.ndarray,
                 initial: np.ndarray | None = None,
                 read_outs: dict[str, Callable[[], Estimate | None]] | None = None) -> list[FrameRecord]:
    """Reset ``localizer`` (with ``initial`` (x, y, alpha) if given) and step it through ``frames``.

    Each of ``read_outs`` (name -> a call that reads the localizer's state out another way, e.g. its filter's
    heaviest cluster) runs after every step; its record, timed as the step plus the call, lands in
    ``FrameRecord.read_outs[name]`` (a call that gives None, e.g. before a filter has particles, records the
    step's own estimate).  One pass thus gives several read-outs of the same state.
    """
    truth = planar_pose(scene.poses[frames])
    localizer.reset(initial)
    records = []
    for k, i in enumerate(frames):
        rgb, depth = scene.rgb[i], scene.depth[i].astype(np.float32) / 1000.0
        est = localizer.step(rgb, depth, None if k == 0 else odometry[k], tilt=camera_tilt(scene.poses[i]))
        record = _record(i, est, truth[k], est.ms, est.predict_only)
        for name, read_out in (read_outs or {}).items():
            t0 = time.perf_counter()
            other = read_out() or est
            ms = est.ms + 1000.0 * (time.perf_counter() - t0)
            record.read_outs[name] = _record(i, other, truth[k], ms, est.predict_only)
        records.append(record)
    return records


def summarise(records: list[FrameRecord], success_m: float) -> dict[str, float | None]:
    """Table II numbers of a list of frames: e_dist (m), e_ori (deg), rr (fraction), ms (median), frames; e_ori
    and ms are None for a method that gives neither (every record NaN: :func:`map_centre_records`)."""
    if not records:
        raise ValueError("summarise: no frames were evaluated")
    d = np.array([r.e_dist for r in records])
    o = np.array([r.e_ori for r in records])
    ms = np.array([r.ms for r in records])
    return {"e_dist": float(d.mean()), "e_ori": None if np.isnan(o).all() else float(o.mean()),
            "rr": float((d < success_m).mean()), "ms": None if np.isnan(ms).all() else float(np.median(ms)),
            "e_dist_median": float(np.median(d)), "frames": len(records)}


MAP_CENTRE = "map_centre"
"""The trivial baseline of Table II: no image, every frame placed at the centre of the map's observed cells."""


def observed_centre(global_map: GlobalMap) -> np.ndarray:
    """(x, y) [2] metres: the mean of the centres of the map's observed cells (N > 0)."""
    u, v = np.nonzero(global_map.N.numpy() > 0)
    if not len(u):
        raise ValueError("observed_centre: the map has no observed cell")
    x0, y0 = global_map.grid.origin_xy
    s = global_map.grid.cell_size
    return np.array([x0 + (u.mean() + 0.5) * s, y0 + (v.mean() + 0.5) * s])


def map_centre_records(scene: SceneFrames, frames: np.ndarray, centre_xy: np.ndarray) -> list[FrameRecord]:
    """:data:`MAP_CENTRE` on ``frames``: every estimate at ``centre_xy`` [2], whatever the image. It has no
    heading (e_ori NaN: undefined, not the prior's yaw) and costs no time (ms NaN); its e_dist and RR say how
    much of a method's accuracy the map's extent alone gives."""
    truth = planar_pose(scene.poses[frames])
    estimate = np.array([centre_xy[0], centre_xy[1], np.nan])
    return [FrameRecord(frame=int(i), estimate=estimate.copy(), truth=t, e_dist=float(np.hypot(*(centre_xy - t[:2]))),
                        e_ori=float("nan"), ms=float("nan"), predict_only=False, converged=False)
            for i, t in zip(frames, truth, strict=True)]


def failure_headings(records: list[FrameRecord], success_m: float) -> dict[str, float | int | None]:
    """How the failed frames (e_dist >= ``success_m``) are wrong in heading.

    Each failure's yaw error (0-180 degrees) is put at its nearest multiple of 90 degrees: ``near_90`` and
    ``near_180`` are the shares of failures that are a quarter or a half turn off (the pose of a twin of the
    true view: a room that looks alike turned), ``near_0`` those with about the right heading at the wrong
    place.  ``residual_deg`` is the median distance of the yaw errors from their multiple (small: the twins
    are sharp).  Shares and the residual are None when no frame failed."""
    e = np.array([r.e_dist for r in records], dtype=np.float64)
    ori = np.array([r.e_ori for r in records], dtype=np.float64)[e >= success_m]
    out: dict[str, float | int | None] = {"frames": len(records), "failures": int(len(ori))}
    if len(ori) == 0:
        return out | {"near_0": None, "near_90": None, "near_180": None, "residual_deg": None}
    quarter = np.clip(np.rint(ori / 90.0), 0, 2)
    for k, key in enumerate(("near_0", "near_90", "near_180")):
        out[key] = float((quarter == k).mean())
    out["residual_deg"] = float(np.median(np.abs(ori - 90.0 * quarter)))
    return out


def paired_comparison(a: list[FrameRecord], b: list[FrameRecord], success_m: float) -> dict[str, float | int]:
    """Method ``b`` against method ``a`` on the same frames (a and b in the same order, same frame indices).

    ``only_a`` / ``only_b``: frames that one succeeds on (e_dist < ``success_m``) and the other fails;
    ``rr_p``: the exact two-sided McNemar test of those discordant frames (binomial, p = 1/2);
    ``e_dist_diff``: mean of b's e_dist minus a's (m; negative = b more accurate); ``b_closer``: frames where
    b's error is smaller; ``e_dist_p``: the two-sided Wilcoxon signed-rank test of the paired errors.  Both
    tests take the frames as independent, which frames of one sequence are not: the true p-values are larger,
    so a large p here means the difference is within chance."""
    from scipy.stats import binomtest, wilcoxon

    if len(a) != len(b) or [r.frame for r in a] != [r.frame for r in b]:
        raise ValueError("paired_comparison: the two methods must have run on the same frames in the same order")
    if not a:
        raise ValueError("paired_comparison: no frames were evaluated")
    da = np.array([r.e_dist for r in a], dtype=np.float64)
    db = np.array([r.e_dist for r in b], dtype=np.float64)
    ok_a, ok_b = da < success_m, db < success_m
    only_a, only_b = int((ok_a & ~ok_b).sum()), int((ok_b & ~ok_a).sum())
    rr_p = binomtest(only_a, only_a + only_b, 0.5).pvalue if only_a + only_b else 1.0
    diff = db - da
    e_dist_p = wilcoxon(diff).pvalue if np.any(diff != 0) else 1.0
    return {"frames": len(a), "rr_a": float(ok_a.mean()), "rr_b": float(ok_b.mean()), "only_a": only_a,
            "only_b": only_b, "rr_p": float(rr_p), "e_dist_diff": float(diff.mean()),
            "b_closer": int((diff < 0).sum()), "e_dist_p": float(e_dist_p)}


def records_to_arrays(records: list[FrameRecord]) -> dict[str, np.ndarray]:
    """Per-frame arrays for saving (npz) and plotting: frame [T], estimate/truth [T, 3], e_dist, e_ori, ms,
    predict_only and converged [T]."""
    return {"frame": np.array([r.frame for r in records], dtype=np.int64),
            "estimate": np.stack([r.estimate for r in records]), "truth": np.stack([r.truth for r in records]),
            "e_dist": np.array([r.e_dist for r in records]), "e_ori": np.array([r.e_ori for r in records]),
            "ms": np.array([r.ms for r in records]),
            "predict_only": np.array([r.predict_only for r in records]),
            "converged": np.array([r.converged for r in records])}


# --------------------------------------------------------------------------- the methods of Table II

METHODS = ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf", "loc_nerf")
"""Table II rows in the paper's order; ``rnr_map_pp`` is the model the top-level weight / pe choose."""

CORRELATION_METHODS = {"rnr_map": ("rnr_map", False), "rnr_map_pf": ("rnr_map", True),
                       "rnr_map_pp": ("proposed", False), "rnr_map_pp_pf": ("proposed", True)}
"""Table II's correlation rows -> (localizer / autoencoder key, with the particle filter)."""

LABELS = {"rnr_map": "RNR-Map", "rnr_map_pf": "RNR-Map w/ PF", "rnr_map_pp": "RNR-Map++",
          "rnr_map_pp_pf": "RNR-Map++ w/ PF", "loc_nerf": "Loc-NeRF"}


def kidnapped_sequence(frames: np.ndarray) -> tuple[np.ndarray, int]:
    """A kidnapping test sequence: the first half of ``frames``, then (teleport) the second half reversed,
    so the camera jumps from the middle of the trajectory to its end.  Returns (frames, jump index)."""
    half = len(frames) // 2
    return np.concatenate([frames[:half], frames[half:][::-1]]), half


def recovery_frames(records: list[FrameRecord], jump: int, success_m: float) -> int | None:
    """Frames after the teleport at index ``jump`` until the error is below ``success_m`` and stays
    there for the rest of the sequence (None if it never does)."""
    d = np.array([r.e_dist for r in records[jump:]])
    bad = np.flatnonzero(d >= success_m)
    if not len(bad):
        return 0
    return None if bad[-1] == len(d) - 1 else int(bad[-1] + 1)
