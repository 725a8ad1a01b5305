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


def summarise(results: Path, names: list[str], tags: list[str], baseline: str) -> dict:
    """Read ``results/<design>/eval_recon_<variant>.json`` -> {"runs": {design: {variant: {full, seen_minus_full}}},
    "vs_baseline": {design: {variant: {key: difference}}}} (a ConfigError naming a missing file)."""
    runs: dict = {}
    for name in names:
        for tag in tags:
            path = results / name / f"eval_recon_{tag}.json"
            if not path.is_file():
                raise ConfigError(f"{path}: missing; run the study's eval_recon@{name}-{tag} stage first")
            data = json.loads(path.read_text())
            full = {k: data["full"][k] for k in KEYS if k in data["full"]}
            runs.setdefault(name, {})[tag] = {"full": full, "frames": data["full"]["frames"],
                                              "seen_minus_full": data["seen"]["psnr"] - data["full"]["psnr"]}
    vs = {name: {tag: {k: runs[name][tag]["full"][k] - runs[baseline][tag]["full"][k]
                       for k in ("psnr", "psnr_over_oracle", "ssim", "depth_abs_m") if k in runs[name][tag]["full"]}
                 for tag in tags} for name in names if name != baseline}
    return {"baseline": baseline, "runs": runs, "vs_baseline": vs}


def markdown(out: dict, changes: dict) -> str:
    """The summary as a Markdown table, one row per (design, variant)."""
    lines = ["| design | changes | variant | Full PSNR | over mean colour | SSIM | depth abs | Seen - Full | "
             f"PSNR vs {out['baseline']} |", "|---|---|---|--:|--:|--:|--:|--:|--:|"]
    for name, per_variant in out["runs"].items():
        text = ", ".join(f"`{k}: {v}`" for k, v in changes[name].items()) or "defaults"
        for tag, run in per_variant.items():
            f = run["full"]
            delta = out["vs_baseline"].get(name, {}).get(tag, {}).get("psnr")
            lines.append(f"| {name} | {text} | {tag} | {f['psnr']:.2f} dB | {f['psnr_over_oracle']:+.2f} | "
                         f"{f['ssim']:.3f} | {f['depth_abs_m']:.3f} m | {run['seen_minus_full']:+.2f} | "
                         + ("" if delta is None else f"{delta:+.2f} dB") + " |")
    return "\n".join(lines) + "\n"


def main(cfg: Config, results: Path, summary: Path, table: Path) -> str:
    found, tags = designs(), variants()
    out = summarise(results, list(found), tags, str(study_file(STUDY)["baseline"]))
    out["train_autoencoder_steps"] = cfg.train_autoencoder.steps
    atomic_write_json(summary, out)
    atomic_write_text(table, markdown(out, found))
    lines = [f"{name} {tag}: {d['psnr']:+.2f} dB, depth {d['depth_abs_m']:+.3f} m"
             for name, per in out["vs_baseline"].items() for tag, d in per.items()]
    return f"vs {out['baseline']}: " + ("; ".join(lines) or "no other design")


if __name__ == "__main__":
    run_study_stage("studies.renderer_design.aggregate", main, __doc__, ARGUMENTS)
