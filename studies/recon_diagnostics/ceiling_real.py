"""Diagnostic stage ``ceiling_real``: the ``ceiling`` stage's upper bound on the real scenes of ``data.real``.

Each real scene is read as ``eval_real`` reads it (:func:`rnr.data.real.load_real_scene`: gravity estimated, f =
128, its map frames ``resize.map_fraction`` of them, uniformly) and its Full frames are ``eval_real``'s (every
:func:`rnr.evaluation.recon.full_frames_stride`-th); each is painted at its sensor-depth points from the map frames'
per-(cell, band) colour table and scored against its own mean colour, for every band count and cell size of the
study's params.  It says what the issue's real-scene bar (RNR-Map++ at the mean colour + 3 dB) asks of a map that
draws each (cell, band) in one colour, as ``ceiling`` does for the synthetic bar."""

from __future__ import annotations

from pathlib import Path

from rnr.config import Config
from rnr.data.real import load_real_scene
from rnr.evaluation.recon import evaluation_sets, full_frames_stride
from rnr.io.atomic import atomic_write_json, atomic_write_text
from studies.common import SCENE_DIRS, check_real_scene_dirs, paths, run_study_stage, study_file
from studies.recon_diagnostics.ceiling import ceiling_results, ceiling_table, paper_row
from studies.recon_diagnostics.figures import example_grid

ARGUMENTS = (SCENE_DIRS, *paths("metrics", "table", "figure"))


def main(cfg: Config, scene_dirs: list[Path], metrics: Path, table: Path, figure: Path) -> str:
    check_real_scene_dirs(cfg, scene_dirs, "ceiling_real")
    own = study_file("recon_diagnostics")
    mc = cfg.model.map
    out, lines, examples, summary = {}, [], [], []
    for real in cfg.data.real:
        scene = load_real_scene(real, cfg)
        stride = full_frames_stride(len(scene), cfg.eval_real.full_frames)
        full = evaluation_sets(scene, stride, 0)["full"]
        results, panels = ceiling_results([(scene, full)], own["bands"], own["cell_divisions"], mc,
                                          example_frame=int(full[len(full) // 2]))
        out[real.scene] = {"frames": len(scene), "full_stride": stride, "map_frames": len(scene.map_frames),
                           "gravity": scene.info["gravity"].get("method"), "results": results}
        lines += [f"### {real.scene}", "", *ceiling_table(results),
                  f"\n{results[0]['frames']} Full frames (stride {stride} over its {len(scene)}), painted from the "
                  f"per-(cell, band) mean colour of its {len(scene.map_frames)} map frames at their sensor-depth "
                  f"points; pixels without sensor depth (or in a (cell, band) the map frames never saw) keep the "
                  f"frame's mean colour.", ""]
        examples += [dict(p, label=f"{real.scene}: {p['label']}") for p in panels]
        paper = paper_row(results, mc)
        summary.append(f"{real.scene} {paper['psnr_over_oracle']:+.2f} dB")
    atomic_write_json(metrics, out)
    atomic_write_text(table, "\n".join(lines))
    example_grid(examples, figure, "Real scenes painted from a per-cell, per-height-band colour table (true depth)")
    return f"s = {mc.cell_size:g} m, 8 bands, over each frame's mean colour: " + ", ".join(summary)


if __name__ == "__main__":
    run_study_stage("studies.recon_diagnostics.ceiling_real", main, __doc__, ARGUMENTS)
