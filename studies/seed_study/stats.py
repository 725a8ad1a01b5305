"""Table I over training seeds, summarised: each variant's figures over seeds and its paired difference from
RNR-Map (``false_false``) on the same seed.

One 600-step training of the default profile moves Full PSNR by 1-1.6 dB between seeds
(docs/studies/table1-seeds.md), more than the differences Table I is about, so one run per variant cannot say
whether RNR-Map++ beats RNR-Map.  The seed study trains each variant with several ``train_seed`` values on the
same data (``data_seed`` unchanged) and evaluates each on the same test frames; this module reads its results
and gives

- per variant: Full / Seen PSNR and SSIM, the map gain and the weight head's share at its bound, as the mean
  and sample standard deviation over seeds, and every seed's value;
- per variant against RNR-Map: the per-seed difference of Full and of Seen PSNR (same seed, same frames), its
  mean, standard deviation and two-sided 95 % Student-t interval of the mean (``scipy.stats.t``), and the
  number of seeds on which the variant is ahead.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from rnr.errors import DataError
from rnr.reporting.recon_table import PAPER_TABLE_I, VARIANT_LABELS, VARIANT_ORDER

BASELINE = "false_false"
"""Every variant is compared with RNR-Map (no weight, no PE) of the same seed."""
CONFIDENCE = 0.95
FIGURES = ("full_psnr", "seen_psnr", "full_ssim", "seen_ssim", "map_gain_db")
PAIRED = ("full_psnr", "seen_psnr")
"""The figures whose per-seed difference from RNR-Map's is summarised."""


def result_paths(results: Path, seed: int, tag: str) -> tuple[Path, Path]:
    """The ``eval_recon`` and ``train`` results of one seed and variant under ``results``."""
    return Path(results) / f"seed{seed}" / f"eval_recon_{tag}.json", Path(results) / f"seed{seed}" / f"train_{tag}.json"


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise DataError(f"{path}: missing; run its stage first (dvc repro studies/seed_study/dvc.yaml)") from None
    except json.JSONDecodeError as exc:
        raise DataError(f"{path}: not valid JSON ({exc})") from None


def read_results(results: Path, seeds: Sequence[int], tags: Sequence[str]) -> dict[int, dict[str, dict[str, Any]]]:
    """``{seed: {tag: {full_psnr, seen_psnr, full_ssim, seen_ssim, map_gain_db[, logit_saturated, logit_std]}}}``
    from the stages' results; each must say it was trained with that seed."""
    out: dict[int, dict[str, dict[str, Any]]] = {}
    for seed in seeds:
        out[seed] = {}
        for tag in tags:
            eval_path, train_path = result_paths(results, seed, tag)
            r, train = _read_json(eval_path), _read_json(train_path)
            for path, blob in ((eval_path, r), (train_path, train)):
                if blob.get("train_seed") != seed:
                    raise DataError(f"{path}: train_seed is {blob.get('train_seed')!r}, expected {seed}")
            row = {"full_psnr": r["full"]["psnr"], "seen_psnr": r["seen"]["psnr"], "full_ssim": r["full"]["ssim"],
                   "seen_ssim": r["seen"]["ssim"], "map_gain_db": r["full"]["map_gain_db"]}
            for key in ("logit_saturated", "logit_std"):
                if train.get(key) is not None:
                    row[key] = train[key]
            out[seed][tag] = row
    return out


def mean_std(values: Sequence[float]) -> dict[str, Any]:
    """Mean, sample standard deviation (None for one value), count and the values themselves."""
    a = np.asarray(values, dtype=float)
    return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if a.size > 1 else None, "n": int(a.size),
            "values": [float(v) for v in a]}


def t_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, float] | None:
    """Two-sided Student-t interval (``confidence``) of the mean of ``values``; None for fewer than two."""
    a = np.asarray(values, dtype=float)
    if a.size < 2:
        return None
    half = float(stats.t.ppf(0.5 + confidence / 2, a.size - 1)) * float(a.std(ddof=1)) / math.sqrt(a.size)
    return float(a.mean()) - half, float(a.mean()) + half


def paired(values: Sequence[float], baseline: Sequence[float]) -> dict[str, Any]:
    """The per-seed differences ``values - baseline``: :func:`mean_std`, the 95 % interval of their mean
    (``ci95``, None for one seed) and ``wins``, the seeds with a positive difference."""
    diffs = [float(a) - float(b) for a, b in zip(values, baseline, strict=True)]
    ci = t_interval(diffs)
    return {**mean_std(diffs), "ci95": None if ci is None else [ci[0], ci[1]], "wins": int(sum(d > 0 for d in diffs))}


def summarise(results: dict[int, dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """Per variant its figures over seeds; per variant but RNR-Map its :func:`paired` differences from RNR-Map's
    Full and Seen PSNR (when RNR-Map is among the results)."""
    seeds = sorted(results)
    tags = [t for t in VARIANT_ORDER if all(t in results[s] for s in seeds)]
    variants: dict[str, Any] = {}
    for tag in tags:
        rows = [results[s][tag] for s in seeds]
        variants[tag] = {k: mean_std([r[k] for r in rows]) for k in FIGURES}
        for key in ("logit_saturated", "logit_std"):
            if all(key in r for r in rows):
                variants[tag][key] = mean_std([r[key] for r in rows])
    against: dict[str, Any] = {}
    if BASELINE in tags:
        for tag in (t for t in tags if t != BASELINE):
            against[tag] = {k: paired([results[s][tag][k] for s in seeds], [results[s][BASELINE][k] for s in seeds])
                            for k in PAIRED}
    return {"train_seeds": seeds, "variants": variants, "vs_rnr_map": against}


def _pm(stat: dict[str, Any], fmt: str = ".2f") -> str:
    return f"{stat['mean']:{fmt}}" + ("" if stat["std"] is None else f" ± {stat['std']:{fmt}}")


def _ci(d: dict[str, Any]) -> str:
    return "n/a (one seed)" if d["ci95"] is None else f"{d['ci95'][0]:+.2f} … {d['ci95'][1]:+.2f}"


def markdown(summary: dict[str, Any], steps: int) -> str:
    """Two tables: each variant's figures over seeds, and its Full / Seen PSNR minus RNR-Map's, seed by seed."""
    seeds = ", ".join(str(s) for s in summary["train_seeds"])
    lines = [f"Table I over training seeds {seeds} (mean ± sample std over seeds; each seed one {steps}-step "
             "training per variant on the same data, evaluated on the same test frames).", "",
             "| variant | Full PSNR [dB] | per seed | Seen PSNR [dB] | Full SSIM | map gain [dB] "
             "| weight logits at the bound (std), end of training | paper Full PSNR |",
             "|---|--:|---|--:|--:|--:|--:|--:|"]
    for tag, v in summary["variants"].items():
        per_seed = " / ".join(f"{x:.2f}" for x in v["full_psnr"]["values"])
        sat, std = v.get("logit_saturated"), v.get("logit_std")
        sat_text = "—" if sat is None or std is None else " / ".join(
            f"{x:.0%} ({y:.2f})" for x, y in zip(sat["values"], std["values"], strict=True))
        lines.append(f"| {VARIANT_LABELS[tag]} | {_pm(v['full_psnr'])} | {per_seed} | {_pm(v['seen_psnr'])} "
                     f"| {_pm(v['full_ssim'], '.3f')} | {_pm(v['map_gain_db'])} | {sat_text} "
                     f"| {PAPER_TABLE_I[tag]['full'][0]:.2f} |")
    if summary["vs_rnr_map"]:
        lines += ["", f"PSNR minus RNR-Map's, seed by seed ({CONFIDENCE:.0%} Student-t interval of the mean; paper, "
                      "Full: weight only +0.29, PE only +2.65, RNR-Map++ +2.79 dB):", "",
                  "| variant | Full: mean [dB] | per seed | 95 % interval | seeds ahead "
                  "| Seen: mean [dB] | 95 % interval | seeds ahead |",
                  "|---|--:|---|---|--:|--:|---|--:|"]
        for tag, d in summary["vs_rnr_map"].items():
            full, seen = d["full_psnr"], d["seen_psnr"]
            per_seed = " / ".join(f"{x:+.2f}" for x in full["values"])
            lines.append(f"| {VARIANT_LABELS[tag]} | {full['mean']:+.2f} | {per_seed} | {_ci(full)} "
                         f"| {full['wins']} of {full['n']} | {seen['mean']:+.2f} | {_ci(seen)} "
                         f"| {seen['wins']} of {seen['n']} |")
    return "\n".join(lines) + "\n"
