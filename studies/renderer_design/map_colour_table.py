"""Renderer-design stage ``map_colour_table``: every ``map_colour@<design>-<variant>`` probe in one table,
``map_colour.md``, each score in dB over the frames' mean colour on the same pixels."""

from __future__ import annotations

import json
from pathlib import Path

from rnr.config import Config, ConfigError
from rnr.io.atomic import atomic_write_text
from studies.common import paths, run_study_stage
from studies.renderer_design.design import variants
from studies.renderer_design.map_colour import BANDS, probe_settings

ARGUMENTS = paths("results", "table")


def read_probes(results: Path, probed: list[str], tags: list[str]) -> dict[str, dict[str, dict | None]]:
    """``results/<design>/map_colour_<variant>.json`` of every probed design and variant; None for a probe not run yet
    (the study's full ``dvc repro`` runs them all; a partial one leaves rows that say so)."""
    out: dict[str, dict[str, dict | None]] = {}
    for design in probed:
        for tag in tags:
            path = results / design / f"map_colour_{tag}.json"
            out.setdefault(design, {})[tag] = json.loads(path.read_text()) if path.is_file() else None
    if not any(r for per in out.values() for r in per.values()):
        raise ConfigError(f"{results}: no map_colour_<variant>.json of {probed}; run the study's map_colour stages")
    return out


def table_markdown(results: dict[str, dict[str, dict | None]]) -> str:
    """One row per probed (design, variant): every score, and each above the frames' mean colour."""
    lines = ["| design | variant | test pixels | mean colour | pixels' latents (1 / 8 bands) | their read-out on the "
             "cells | cell latents (1 / 8) | cells with beta uniform (1 / 8) | looked-up latents (1 / 8) | field at "
             "the true point | colour table (1 / 8 bands) |", "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|"]
    for design, per in results.items():
        for tag, r in per.items():
            if r is None:
                lines.append(f"| {design} | {tag} | not run: `dvc repro -s studies/renderer_design/dvc.yaml:"
                             f"map_colour@{design}-{tag}` |" + " |" * 8)
                continue

            def over(key: str, r=r) -> str:
                return f"{r[key] - r['mean_colour']:+.2f}"
            cells = [f"{over(a)} / {over(f'{a[:-2]}_{BANDS}')}" if a in r else "–"
                     for a in ("pixel_1", "pixel_on_cell_1", "cell_1", "cell_uniform_1", "lookup_1")]
            lines.append(f"| {design} | {tag} | {r['pixels']} | {r['mean_colour']:.2f} dB | {' | '.join(cells)} | "
                         f"{over('field')} | {over('table1')} / {over(f'table{BANDS}')} |")
    lines.append("")
    lines.append("dB over the mean colour of each frame's sampled pixels, mean over test frames (every "
                 "`map_colour.stride`-th frame of the test scenes, the pixels whose (cell, 8-band) the colour "
                 "table holds); read-outs fitted on the first `map_colour.train_scenes` training scenes' maps. Cells "
                 "with beta uniform: the same latents registered with every weight logit 0 (– without the weighted "
                 "map, where it is the cells' column).")
    return "\n".join(lines) + "\n"


def main(params: Config, results: Path, table: Path) -> str:
    probed, _, _ = probe_settings()
    found = read_probes(results, probed, variants())
    atomic_write_text(table, table_markdown(found))
    done = sum(r is not None for per in found.values() for r in per.values())
    return f"{table}: {done} of {sum(len(per) for per in found.values())} (design, variant) probes"


if __name__ == "__main__":
    run_study_stage("studies.renderer_design.map_colour_table", main, __doc__, ARGUMENTS)
