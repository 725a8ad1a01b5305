"""Renderer-design stage ``aggregate``: every (design, variant)'s Table I figures beside the frames' mean colour,
and each design minus the baseline design on the same variant: ``summary.json`` (metrics) and ``recon_designs.md``."""

from __future__ import annotations

import json
from pathlib import Path

from rnr.config import Config, ConfigError
from rnr.io.atomic import atomic_write_json, atomic_write_text
from studies.common import paths, run_study_stage, study_file
from studies.renderer_design.design import STUDY, designs, variants

ARGUMENTS = paths("results", "summary", "table")
KEYS = ("psnr", "ssim", "oracle_psnr", "psnr_over_oracle", "depth_abs_m", "depth_abs_rel", "map_gain_db")


def baseline_of(name: str, found: dict[str, dict], baseline: str) -> str:
    """The compared design that ``name`` is measured against: the baseline design's changes with ``name``'s own
    ``train_seed`` (if it sets one), so a design repeated on another seed meets the baseline on that seed."""
    want = dict(found[baseline])
    if "train_seed" in found[name]:
        want["train_seed"] = found[name]["train_seed"]
    for other, changes in found.items():
        if changes == want:
            return other
    raise ConfigError(f"studies/{STUDY}/params.yaml: design {name!r} has no baseline to meet: compare a design with "
                      f"the changes {want}")


def scenes_ahead(run: dict, base: dict) -> dict:
    """How many of the scenes both runs evaluated the run renders at a higher Full PSNR than ``base``."""
    common = sorted(set(run["scene_psnr"]) & set(base["scene_psnr"]))
    return {"scenes_ahead": sum(run["scene_psnr"][s] > base["scene_psnr"][s] for s in common), "scenes": len(common)}


def summarise(results: Path, found: dict[str, dict], tags: list[str], baseline: str) -> dict:
    """Read ``results/<design>/eval_recon_<variant>.json`` -> {"runs": {design: {variant: {full, seen_minus_full}}},
    "vs_baseline": {design: {"against": design, variant: {key: difference}}}}. A (design, variant) not evaluated yet
    is None in ``runs`` and left out of ``vs_baseline`` (the study's full ``dvc repro`` evaluates them all; the table
    says which a partial one left); a ConfigError if none is."""
    runs: dict = {}
    for name in found:
        for tag in tags:
            path = results / name / f"eval_recon_{tag}.json"
            if not path.is_file():
                runs.setdefault(name, {})[tag] = None
                continue
            data = json.loads(path.read_text())
            full = {k: data["full"][k] for k in KEYS if k in data["full"]}
            runs.setdefault(name, {})[tag] = {"full": full, "frames": data["full"]["frames"],
                                              "seen_minus_full": data["seen"]["psnr"] - data["full"]["psnr"],
                                              "scene_psnr": {scene: row["full"]["psnr"]
                                                             for scene, row in data.get("scenes", {}).items()}}
    if not any(run for per in runs.values() for run in per.values()):
        raise ConfigError(f"{results}: no eval_recon_<variant>.json of {sorted(found)}; run the study's eval_recon "
                          "stages first")
    vs = {}
    for name in found:
        against = baseline_of(name, found, baseline)
        pairs = {tag: {**{k: runs[name][tag]["full"][k] - runs[against][tag]["full"][k]
                          for k in ("psnr", "psnr_over_oracle", "ssim", "depth_abs_m")},
                       **scenes_ahead(runs[name][tag], runs[against][tag])}
                 for tag in tags if against != name and runs[name][tag] and runs[against][tag]}
        if pairs:
            vs[name] = {"against": against, **pairs}
    return {"baseline": baseline, "runs": runs, "vs_baseline": vs}


def full_cells(f: dict) -> str:
    """A run's Full figures as table cells: PSNR, over the mean colour, SSIM, depth error."""
    return f"{f['psnr']:.2f} dB | {f['psnr_over_oracle']:+.2f} | {f['ssim']:.3f} | {f['depth_abs_m']:.3f} m"


def markdown(out: dict, changes: dict) -> str:
    """The summary as a Markdown table, one row per (design, variant)."""
    lines = ["| design | changes | variant | Full PSNR | over mean colour | SSIM | depth abs | Seen - Full | "
             "PSNR vs baseline | scenes ahead |", "|---|---|---|--:|--:|--:|--:|--:|--:|--:|"]
    for name, per_variant in out["runs"].items():
        text = ", ".join(f"`{k}: {v}`" for k, v in changes[name].items()) or "defaults"
        for tag, run in per_variant.items():
            if run is None:
                lines.append(f"| {name} | {text} | {tag} | not run: `dvc repro -s studies/renderer_design/dvc.yaml:"
                             f"eval_recon@{name}-{tag}` |" + " |" * 6)
                continue
            f = run["full"]
            pair = out["vs_baseline"].get(name, {}).get(tag)
            against = out["vs_baseline"].get(name, {}).get("against")
            lines.append(f"| {name} | {text} | {tag} | {full_cells(f)} | {run['seen_minus_full']:+.2f} | "
                         + ("" if pair is None else f"{pair['psnr']:+.2f} dB ({against})") + " | "
                         + ("" if pair is None else f"{pair['scenes_ahead']} of {pair['scenes']}") + " |")
    return "\n".join(lines) + "\n"


def main(cfg: Config, results: Path, summary: Path, table: Path) -> str:
    found, tags = designs(), variants()
    out = summarise(results, found, tags, str(study_file(STUDY)["baseline"]))
    out["train_autoencoder_steps"] = cfg.train_autoencoder.steps
    atomic_write_json(summary, out)
    atomic_write_text(table, markdown(out, found))
    lines = [f"{name} {tag}: {per[tag]['psnr']:+.2f} dB, depth {per[tag]['depth_abs_m']:+.3f} m vs {per['against']}"
             for name, per in out["vs_baseline"].items() for tag in tags if tag in per]
    return "; ".join(lines) or "no design besides the baseline"


if __name__ == "__main__":
    run_study_stage("studies.renderer_design.aggregate", main, __doc__, ARGUMENTS)
