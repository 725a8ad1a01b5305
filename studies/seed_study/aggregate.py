"""Seed-study stage ``aggregate``: every variant's figures over the seeds of ``studies/seed_study/params.yaml``
and its paired difference from RNR-Map (:mod:`studies.seed_study.stats`), from the results folder of the
``train`` and ``eval_recon`` stages: the summary (metrics) and its Markdown table."""

from pathlib import Path

from rnr.config import Config, ConfigError
from rnr.io.atomic import atomic_write_json, atomic_write_text
from studies.common import TAGS, paths, run_study_stage, study_params
from studies.seed_study.stats import BASELINE, markdown, read_results, summarise

ARGUMENTS = paths("results", "summary", "table")


def main(cfg: Config, results: Path, summary: Path, table: Path) -> str:
    axes = study_params("seed_study", {"train_seeds": int, "variants": str})
    unknown = sorted(set(axes["variants"]) - set(TAGS))
    if unknown:
        raise ConfigError(f"studies/seed_study/params.yaml: unknown variants {unknown}; expected some of {list(TAGS)}")
    out = summarise(read_results(results, axes["train_seeds"], axes["variants"]))
    out["train_autoencoder_steps"] = cfg.train_autoencoder.steps
    atomic_write_json(summary, out)
    atomic_write_text(table, markdown(out, cfg.train_autoencoder.steps))
    lines = [f"{tag}: Full PSNR {d['full_psnr']['mean']:+.2f} dB vs {BASELINE}"
             + ("" if d["full_psnr"]["ci95"] is None else
                " (95 % interval {:+.2f} … {:+.2f})".format(*d["full_psnr"]["ci95"]))
             for tag, d in out["vs_rnr_map"].items()]
    return f"{len(out['train_seeds'])} seeds; " + ("; ".join(lines) or "no RNR-Map to compare with")


if __name__ == "__main__":
    run_study_stage("studies.seed_study.aggregate", main, __doc__, ARGUMENTS)
