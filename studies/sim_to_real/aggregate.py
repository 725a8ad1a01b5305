"""Sim-to-real stage ``aggregate``: every (design, variant)'s Table I on the synthetic test scenes and on each real
scene of ``data.real``, beside the frames' mean colour and against the baseline design on the same variant:
``summary.json`` (metrics) and ``sim_to_real.md``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rnr.config import Config, ConfigError
from rnr.io.atomic import atomic_write_json, atomic_write_text
from studies.common import paths, run_study_stage, study_file
from studies.renderer_design.aggregate import full_cells
from studies.renderer_design.design import designs, variants
from studies.sim_to_real.study import STUDY

ARGUMENTS = paths("results", "summary", "table")
KEYS = ("psnr", "psnr_over_oracle", "ssim", "depth_abs_m")
SYNTHETIC = "synthetic test"
"""The row label of the synthetic test scenes (Table I's frames)."""


def _read(path: Path, stage: str) -> dict[str, Any]:
    if not path.is_file():
        raise ConfigError(f"{path}: missing; run the study's {stage} stage first")
    return json.loads(path.read_text())


def summarise(results: Path, names: list[str], tags: list[str], baseline: str) -> dict[str, Any]:
    """``results/<design>/{eval_recon,eval_real}_<variant>.json`` -> {"runs": {design: {variant: {scene set: Full
    figures}}}, "vs_baseline": {design: {variant: {scene set: differences}}}} (scene sets: the synthetic test
    scenes and each real scene)."""
    runs: dict[str, Any] = {}
    for name in names:
        for tag in tags:
            synthetic = _read(results / name / f"eval_recon_{tag}.json", f"eval_recon@{name}-{tag}")
            real = _read(results / name / f"eval_real_{tag}.json", f"eval_real@{name}-{tag}")
            sets = {SYNTHETIC: {k: synthetic["full"][k] for k in KEYS},
                    **{scene: {k: r["full"][k] for k in KEYS} for scene, r in real["scenes"].items()}}
            runs.setdefault(name, {})[tag] = sets
    vs = {name: {tag: {s: {k: runs[name][tag][s][k] - runs[baseline][tag][s][k] for k in KEYS}
                       for s in runs[name][tag]} for tag in tags}
          for name in names if name != baseline}
    return {"baseline": baseline, "runs": runs, "vs_baseline": vs}


def markdown(out: dict[str, Any]) -> str:
    """One row per (design, variant, scene set)."""
    lines = ["| design | variant | scenes | Full PSNR | over mean colour | SSIM | depth abs | PSNR vs baseline | "
             "depth vs baseline |", "|---|---|---|--:|--:|--:|--:|--:|--:|"]
    for name, per_variant in out["runs"].items():
        for tag, sets in per_variant.items():
            for s, f in sets.items():
                d = out["vs_baseline"].get(name, {}).get(tag, {}).get(s)
                lines.append(f"| {name} | {tag} | {s} | {full_cells(f)} | "
                             + ("" if d is None else f"{d['psnr']:+.2f} dB") + " | "
                             + ("" if d is None else f"{d['depth_abs_m']:+.3f} m") + " |")
    return "\n".join(lines) + "\n"


def main(cfg: Config, results: Path, summary: Path, table: Path) -> str:
    found, tags = designs(STUDY), variants(STUDY)
    baseline = str(study_file(STUDY)["baseline"])
    out = summarise(results, list(found), tags, baseline)
    out["changes"] = found
    atomic_write_json(summary, out)
    atomic_write_text(table, markdown(out))
    parts = [f"{name} {tag} {s} {d['psnr']:+.2f} dB" for name, per in out["vs_baseline"].items()
             for tag, sets in per.items() for s, d in sets.items()]
    return "against the baseline: " + ("; ".join(parts) or "nothing to compare")


if __name__ == "__main__":
    run_study_stage("studies.sim_to_real.aggregate", main, __doc__, ARGUMENTS)
