"""Seed-study stage ``aggregate``: every variant's figures over the seeds of ``studies/seed_study/params.yaml``
and its paired difference from RNR-Map (:mod:`studies.seed_study.stats`): ``results/summary.json`` (metrics)
and ``results/recon_seeds.md``."""

from pathlib import Path

from rnr.config import Config, ConfigError
from rnr.io.atomic import atomic_write_json, atomic_write_text
from stages._common import run_stage
from studies.common import TAGS, study_params
from studies.seed_study.stats import BASELINE, markdown, read_results, summarise

OUT = Path("studies/seed_study")


def main(cfg: Config) -> str:
    axes = study_params("seed_study", {"train_seeds": int, "variants": str})
    unknown = sorted(set(axes["variants"]) - set(TAGS))
    if unknown:
        raise ConfigError(f"studies/seed_study/params.yaml: unknown variants {unknown}; expected some of {list(TAGS)}")
    summary = summarise(read_results(OUT / "results", axes["train_seeds"], axes["variants"]))
    summary["train_autoencoder_steps"] = cfg.train_autoencoder.steps
    atomic_write_json(OUT / "results" / "summary.json", summary)
    text = markdown(summary, cfg.train_autoencoder.steps)
    atomic_write_text(OUT / "results" / "recon_seeds.md", text)
    lines = [f"{tag}: Full PSNR {d['full_psnr']['mean']:+.2f} dB vs {BASELINE}"
             + ("" if d["full_psnr"]["ci95"] is None else
                " (95 % interval {:+.2f} … {:+.2f})".format(*d["full_psnr"]["ci95"]))
             for tag, d in summary["vs_rnr_map"].items()]
    return f"{len(summary['train_seeds'])} seeds; " + ("; ".join(lines) or "no RNR-Map to compare with")


if __name__ == "__main__":
    run_stage("seed_study/aggregate", main)
