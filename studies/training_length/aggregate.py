"""Training-length stage ``aggregate``: Table I per step count of ``studies/training_length/params.yaml``, each
variant against RNR-Map at the same count (:mod:`studies.training_length.table`), from the results folder of the
``train`` and ``eval_recon`` stages: the summary (metrics), its Markdown table and the figure."""

import json
from pathlib import Path

from rnr.config import Config, ConfigError
from rnr.errors import DataError
from rnr.io.atomic import atomic_write_json, atomic_write_text
from studies.common import TAGS, paths, run_study_stage, study_params
from studies.training_length.table import length_markdown, plot_training_length, read_length_results, summarise_lengths

ARGUMENTS = paths("results", "summary", "table", "figure")


def main(cfg: Config, results: Path, summary: Path, table: Path, figure: Path) -> str:
    axes = study_params("training_length", {"steps": int, "variants": str})
    unknown = sorted(set(axes["variants"]) - set(TAGS))
    if unknown:
        raise ConfigError(f"studies/training_length/params.yaml: unknown variants {unknown}; expected some of "
                          f"{list(TAGS)}")
    out = summarise_lengths(read_length_results(results, axes["steps"], axes["variants"]))
    out["train_seed"] = cfg.train_seed
    histories = {}
    for tag in axes["variants"]:
        path = results / f"history_{tag}.json"
        try:
            histories[tag] = json.loads(path.read_text())
        except FileNotFoundError:
            raise DataError(f"{path}: missing; run its train stage first") from None
    atomic_write_json(summary, out)
    atomic_write_text(table, length_markdown(out, cfg.train_seed))
    plot_training_length(out, histories, figure)
    longest = out["by_steps"][str(out["steps"][-1])]["full_psnr_vs_rnr_map"]
    return (f"{len(out['steps'])} step counts x {len(axes['variants'])} variants; at {out['steps'][-1]} steps "
            + (", ".join(f"{t} {d:+.2f} dB vs false_false" for t, d in longest.items()) or "no RNR-Map to compare"))


if __name__ == "__main__":
    run_study_stage("studies.training_length.aggregate", main, __doc__, ARGUMENTS)
