"""Table I over training seeds: every Weight x PE variant trained with several seeds, compared pairwise.

One 600-step training of the default profile moves Full PSNR by 1-1.6 dB between seeds (README), more
than the differences Table I is about, so one run per variant cannot say whether RNR-Map++ beats RNR-Map.
This module runs the same stages with other ``seed`` values in *lanes* (copies of the repository that
share its ``data/resized``) and summarises the ``eval_recon`` results of all seeds:

- per variant: Full / Seen PSNR and SSIM, the map gain and the weight head's share at its bound, as the
  mean and sample standard deviation over seeds, and every seed's value;
- per variant against RNR-Map (false_false): the per-seed difference of Full PSNR (same seed, same
  test frames) with its mean, standard deviation and a two-sided 95 % Student-t interval over seeds.

The ``seed`` param also draws the synthetic scenes, so a lane keeps the repository's data (a link to
its ``data/resized``) and only its training changes; ``build_maps`` and ``eval_recon`` use no seed.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rnr.model import Variant
from rnr.reporting.recon_table import PAPER_TABLE_I, VARIANT_LABELS, VARIANT_ORDER

BASELINE = "false_false"
"""Every variant's Full PSNR is compared with RNR-Map's (no weight, no PE) of the same seed."""
STAGES = ("train_autoencoder", "build_maps", "eval_recon")
# two-sided 95 % quantiles of Student's t for 1..10 degrees of freedom
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262, 10: 2.228}


def variant_args(tag: str) -> tuple[str, str]:
    """``"true_false"`` -> ``("true", "false")``, the stages' command-line arguments; other tags are errors."""
    if tag not in VARIANT_ORDER:
        raise ValueError(f"unknown variant {tag!r}; expected one of {', '.join(VARIANT_ORDER)}")
    weight, pe = tag.split("_")
    return weight, pe


def variant_from_tag(tag: str) -> Variant:
    """``"true_false"`` -> ``Variant(weight=True, pe=False)``; other tags are errors (as :func:`variant_args`)."""
    weight, pe = variant_args(tag)
    return Variant(weight=weight == "true", pe=pe == "true")


def parse_override(text: str) -> tuple[str, str]:
    """A ``--set`` argument ``"KEY=VALUE"`` -> ``(KEY, VALUE)``; anything else is a ValueError."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise ValueError(f"--set {text!r}: expected KEY=VALUE, e.g. train_autoencoder.logit_l2=0.05")
    return key, value


def run_script(main: Callable[[], int], name: str) -> None:
    """Run a lane script's ``main`` and exit with its code; its expected errors become one line naming ``name``."""
    import sys

    try:
        sys.exit(main())
    except (KeyError, ValueError, FileNotFoundError, FileExistsError) as exc:
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        sys.exit(f"{name}: {message}")


def lane_dir(runs: Path, seed: int) -> Path:
    """Where the lane of ``seed`` lives: ``<runs>/seed<seed>``."""
    return Path(runs) / f"seed{seed}"


def params_seed(repo: Path) -> int:
    """The top-level ``seed`` in ``<repo>/params.yaml``."""
    path = Path(repo) / "params.yaml"
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or not isinstance(data.get("seed"), int):
        raise ValueError(f"{path}: no integer top-level 'seed'")
    return data["seed"]


def tracked_files(repo: Path) -> list[str]:
    """The repository's files as git tracks them (the working-tree versions are what a lane copies)."""
    out = subprocess.run(["git", "-C", str(repo), "ls-files", "-z"], check=True, capture_output=True).stdout
    return [p for p in out.decode().split("\0") if p]


LANE_RECORD = "seed_study_lane.json"
"""A lane's own record of its seed and param overrides (read back by :func:`lane_overrides`)."""


def apply_overrides(params: Path, overrides: dict[str, Any]) -> None:
    """Set dotted ``key=value`` overrides (string values parsed as YAML) in a params file through
    :func:`rnr.config.apply_overlay`: every key must exist already, and the file is rewritten (comments
    kept, atomically) only when the result is valid params."""
    from rnr.config import apply_overlay

    data = yaml.safe_load(params.read_text())
    overlay: dict[str, Any] = {}
    for key, value in overrides.items():
        node, target, parts = data, overlay, key.split(".")
        for i, part in enumerate(parts):
            if not isinstance(node, dict) or part not in node:
                raise KeyError(f"{params}: no param {'.'.join(parts[:i + 1])!r} (from override {key}={value})")
            if i < len(parts) - 1:
                node, target = node[part], target.setdefault(part, {})
        if isinstance(node[parts[-1]], dict):
            raise KeyError(f"{params}: {key!r} is a section, not a param")
        target[parts[-1]] = yaml.safe_load(value) if isinstance(value, str) else value
    overlay_file = params.with_name(f".{params.name}.overrides.yaml")
    overlay_file.write_text(yaml.safe_dump(overlay, sort_keys=False))
    try:
        apply_overlay(overlay_file, params)
    finally:
        overlay_file.unlink()


def lane_overrides(root: Path) -> dict[str, str]:
    """The overrides a lane ran with ({} for the repository itself or a lane without any)."""
    path = Path(root) / LANE_RECORD
    return json.loads(path.read_text())["overrides"] if path.is_file() else {}


def prepare_lane(repo: Path, lane: Path, seed: int, overrides: dict[str, str] | None = None) -> Path:
    """Copy the repository's tracked files into ``lane``, set ``seed`` and any ``overrides`` (dotted keys,
    e.g. ``{"train_autoencoder.steps": "1800"}``) in its params and link its ``data/resized`` to the
    repository's (which must exist: run ``dvc repro resize`` first).

    Copying again over an existing lane refreshes the code and keeps its models, checkpoints and reports, so
    a lane interrupted half way resumes (training resumes from its checkpoint)."""
    repo, lane = Path(repo).resolve(), Path(lane)
    overrides = dict(overrides or {})
    if "seed" in overrides:
        raise KeyError("seed is the lane's own; pass it as the seed, not as an override")
    resized = repo / "data" / "resized"
    if not resized.is_dir():
        raise FileNotFoundError(f"{resized}: no resized data to share; run `dvc repro resize` in {repo} first")
    for rel in tracked_files(repo):
        src = repo / rel
        if src.is_file() and not rel.startswith("reports/"):
            dst = lane / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    apply_overrides(lane / "params.yaml", {"seed": seed, **overrides})
    (lane / LANE_RECORD).write_text(json.dumps({"seed": seed, "overrides": overrides}, indent=1))
    link = lane / "data" / "resized"
    link.parent.mkdir(parents=True, exist_ok=True)
    if link.is_symlink() or link.exists():
        if not link.is_symlink():
            raise FileExistsError(f"{link}: exists and is not a link to {resized}")
        link.unlink()
    os.symlink(resized, link)
    return lane


def run_lane(lane: Path, tags: list[str], python: str) -> None:
    """Run ``train_autoencoder``, ``build_maps`` and ``eval_recon`` of each variant in ``lane`` (skipping
    variants whose ``eval_recon`` result is already there)."""
    for tag in tags:
        if result_path(lane, tag).is_file():
            print(f"{lane}: {tag} already evaluated, skipped", flush=True)
            continue
        for stage in STAGES:
            print(f"{lane}: {stage} {tag}", flush=True)
            subprocess.run([python, "-m", f"stages.{stage}", *variant_args(tag)], cwd=lane, check=True)


def result_path(root: Path, tag: str) -> Path:
    """The ``eval_recon`` result of variant ``tag`` under a repository or lane ``root``."""
    return Path(root) / "reports" / "stages" / f"eval_recon_{tag}.json"


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: missing; run its lane first (scripts/seed_study.py run)") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None


def read_results(roots: dict[int, Path], tags: list[str]) -> dict[int, dict[str, dict[str, Any]]]:
    """``{seed: {tag: {full_psnr, seen_psnr, full_ssim, seen_ssim, map_gain_db, logit_saturated, logit_std}}}`` from the
    ``eval_recon`` (and ``train_autoencoder``) results under each seed's root; each root's params must hold
    that seed."""
    out: dict[int, dict[str, dict[str, Any]]] = {}
    for seed, root in sorted(roots.items()):
        if params_seed(root) != seed:
            raise ValueError(f"{Path(root) / 'params.yaml'}: seed is {params_seed(root)}, expected {seed}")
        out[seed] = {}
        for tag in tags:
            r = _read_json(result_path(root, tag))
            row = {"full_psnr": r["full"]["psnr"], "seen_psnr": r["seen"]["psnr"], "full_ssim": r["full"]["ssim"],
                   "seen_ssim": r["seen"]["ssim"], "map_gain_db": r["full"]["map_gain_db"]}
            train = Path(root) / "reports" / "stages" / f"train_autoencoder_{tag}.json"
            if train.is_file():
                stats = _read_json(train)
                row["logit_saturated"] = stats.get("logit_saturated")
                row["logit_std"] = stats.get("logit_std")
            out[seed][tag] = row
    return out


def mean_std(values: list[float]) -> dict[str, Any]:
    """Mean, sample standard deviation (None for one value) and the values themselves."""
    a = np.asarray(values, dtype=float)
    std = float(a.std(ddof=1)) if a.size > 1 else None
    return {"mean": float(a.mean()), "std": std, "n": int(a.size), "values": [float(v) for v in a]}


def t_interval(values: list[float]) -> tuple[float, float] | None:
    """Two-sided 95 % Student-t interval of the mean of ``values`` (None for fewer than two)."""
    a = np.asarray(values, dtype=float)
    if a.size < 2:
        return None
    dof = a.size - 1
    t = T95.get(dof, 1.96)
    half = t * float(a.std(ddof=1)) / math.sqrt(a.size)
    return float(a.mean()) - half, float(a.mean()) + half


def summarise(results: dict[int, dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """Per variant the mean / std over seeds of each figure, and per variant its Full PSNR difference from
    RNR-Map's on the same seed (mean, std, 95 % interval)."""
    seeds = sorted(results)
    tags = [t for t in VARIANT_ORDER if all(t in results[s] for s in seeds)]
    variants: dict[str, Any] = {}
    for tag in tags:
        rows = [results[s][tag] for s in seeds]
        variants[tag] = {k: mean_std([r[k] for r in rows]) for k in
                         ("full_psnr", "seen_psnr", "full_ssim", "seen_ssim", "map_gain_db")}
        for key in ("logit_saturated", "logit_std"):
            values = [r.get(key) for r in rows]
            if all(v is not None for v in values):
                variants[tag][key] = mean_std(values)
        seen_full = [abs(r["seen_psnr"] - r["full_psnr"]) for r in rows]
        variants[tag]["seen_full_gap_max"] = float(max(seen_full))
    against: dict[str, Any] = {}
    if BASELINE in tags:
        for tag in tags:
            if tag == BASELINE:
                continue
            diffs = [results[s][tag]["full_psnr"] - results[s][BASELINE]["full_psnr"] for s in seeds]
            ci = t_interval(diffs)
            against[tag] = {**mean_std(diffs), "ci95": None if ci is None else [ci[0], ci[1]],
                            "wins": int(sum(d > 0 for d in diffs))}
    return {"seeds": seeds, "variants": variants, "full_psnr_vs_rnr_map": against}


def check_same_overrides(roots: dict[int, Path]) -> dict[str, str]:
    """The overrides every root ran with; roots that ran with different params are an error."""
    found = {seed: lane_overrides(root) for seed, root in roots.items()}
    first = next(iter(found.values()), {})
    for seed, over in found.items():
        if over != first:
            raise ValueError(f"seed {seed} ({roots[seed]}) ran with overrides {over}, another seed with {first}: "
                             "compare lanes of the same params only")
    return first


def _pm(stat: dict[str, Any], fmt: str = ".2f") -> str:
    return f"{stat['mean']:{fmt}}" + ("" if stat["std"] is None else f" ± {stat['std']:{fmt}}")


def markdown(summary: dict[str, Any]) -> str:
    """Two tables: the figures per variant over seeds, and the Full PSNR difference from RNR-Map."""
    seeds = ", ".join(str(s) for s in summary["seeds"])
    lines = [f"Table I over training seeds {seeds} (mean ± sample std over seeds; each seed one 600-step training "
             "of the default profile unless its lane's params say otherwise; the same test frames for every seed).",
             "",
             "| variant | Full PSNR [dB] | per seed | Seen PSNR [dB] | Full SSIM | map gain [dB] "
             "| weight logits at the bound (std), end of training | paper Full PSNR |",
             "|---|--:|---|--:|--:|--:|--:|--:|"]
    for tag, v in summary["variants"].items():
        per_seed = " / ".join(f"{x:.2f}" for x in v["full_psnr"]["values"])
        sat, std = v.get("logit_saturated"), v.get("logit_std")
        if sat is None or std is None:
            sat_text = "—"
        else:
            sat_text = " / ".join(f"{x:.0%} ({y:.2f})" for x, y in zip(sat["values"], std["values"], strict=True))
        lines.append(f"| {VARIANT_LABELS[tag]} | {_pm(v['full_psnr'])} | {per_seed} | {_pm(v['seen_psnr'])} "
                     f"| {_pm(v['full_ssim'], '.3f')} | {_pm(v['map_gain_db'])} | {sat_text} "
                     f"| {PAPER_TABLE_I[tag]['full'][0]:.2f} |")
    if summary["full_psnr_vs_rnr_map"]:
        lines += ["", "Full PSNR minus RNR-Map's, seed by seed (paper: weight only +0.29, PE only +2.65, "
                      "RNR-Map++ +2.79 dB):", "",
                  "| variant | mean [dB] | per seed | 95 % interval of the mean | seeds above RNR-Map |",
                  "|---|--:|---|---|--:|"]
        for tag, d in summary["full_psnr_vs_rnr_map"].items():
            per_seed = " / ".join(f"{x:+.2f}" for x in d["values"])
            ci = "n/a (one seed)" if d["ci95"] is None else f"{d['ci95'][0]:+.2f} … {d['ci95'][1]:+.2f}"
            lines.append(f"| {VARIANT_LABELS[tag]} | {d['mean']:+.2f} | {per_seed} | {ci} | {d['wins']} of {d['n']} |")
    return "\n".join(lines) + "\n"
