"""DVC stage ``bench``: per-component timings, the localizers' speed ratios and the scaling curves.

Writes ``reports/bench.json`` (headline under ``bench``, read by the report stage), the component table
``reports/tables/bench_components.md`` (the report stage owns ``tables/bench.md``) and two figures.
Models are freshly initialised (run times do not depend on trained weights), so the stage reads no
pipeline outputs.  ``bench.threads`` > 0 sets torch's thread count first (0: torch's default).
"""

from pathlib import Path

import torch

from rnr.bench.figures import plot_components, plot_scaling
from rnr.bench.suite import markdown_table, run_bench
from rnr.config import Config
from rnr.io.atomic import atomic_write_json, atomic_write_text
from stages._common import paths, run_stage

ARGUMENTS = paths("out", "table", "fig_components", "fig_scaling")


def main(cfg: Config, out: Path, table: Path, fig_components: Path, fig_scaling: Path) -> str:
    if cfg.bench.threads:
        torch.set_num_threads(cfg.bench.threads)
    report = run_bench(cfg, log=lambda msg: print(f"bench: {msg}", flush=True))
    env = report["environment"]
    where = f"{env['cpu_model']}, {env['threads']} thread(s), {env['device']}"
    atomic_write_json(out, report)
    atomic_write_text(table, markdown_table(report))
    plot_components(report["components"], fig_components, f"Component run times ({where})")
    plot_scaling(report["scaling"], fig_scaling, f"Scaling ({where})")
    b = report["bench"]
    gsn = (f" (GSN-sized renderer: x{b['loc_nerf_gsn_ratio']:.1f}, x{b['optim_gsn_ratio']:.1f})"
           if b.get("loc_nerf_gsn_ratio") is not None else "")
    return (f"F_reg {b['f_reg_ms']:.1f} ms, ours w/ PF {b['localization_pf_ms']:.1f} ms, "
            f"Loc-NeRF x{b['loc_nerf_ratio']:.1f}, optim x{b['optim_ratio']:.1f}{gsn} "
            f"({where}; {report['seconds']:.0f} s)")


if __name__ == "__main__":
    run_stage("bench", main, __doc__, ARGUMENTS)
