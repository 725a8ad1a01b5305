"""DVC stage ``report``: reports/metrics.json (headline), details.json, Tables II-III, timings (md + tex), README.md.

``python -m stages.report`` reads the stages' metrics (schemas: ``rnr/reporting/report.py``); a missing
input stops it with exit code 2 and names the file and the stage that writes it.
``python -m stages.report --from-metrics FILE --out DIR`` renders the tables and README from a
file in the ``details.json`` layout instead (``reports/metrics.json`` holds the headline only: given it, the
``details.json`` beside it is read; no params, data or other inputs read).
"""

import json
import sys
from pathlib import Path

from rnr.config import Config, to_dict
from rnr.errors import DataError
from rnr.reporting.environment import (
    data_summary,
    detect_profile,
    load_overlays,
    machine,
    package_versions,
    param_diffs,
)
from rnr.reporting.report import (
    DETAILS_FILE,
    INPUTS,
    METRICS_FILE,
    RunInfo,
    collect,
    figures_in,
    load_inputs,
    lpips_reason,
    render_from_metrics,
    variant_tag,
    write_report,
)
from stages._common import run_stage, stage_parser

REPORTS = Path("reports")
CONFIGS = Path("configs")


def main(cfg: Config) -> str:
    real_scenes = [real.scene for real in cfg.data.real]
    raw = load_inputs(".", real_scenes)
    proposed = variant_tag(cfg.weight, cfg.pe)
    report = collect(raw, proposed)
    params = to_dict(cfg)
    profile = detect_profile(params, load_overlays(CONFIGS))
    info = RunInfo(profile=profile.label, params_diff=param_diffs(params),
                   data=data_summary(raw["manifest"], INPUTS["manifest"][0]), packages=package_versions(),
                   machine=machine(), figures=figures_in(REPORTS, real_scenes),
                   lpips_reason=lpips_reason(raw["stages"]))
    write_report(report, info, REPORTS)
    h = report.metrics["headline"]
    fmt = lambda v, d, s=1.0: "n/a" if v is None else f"{v * s:.{d}f}"  # noqa: E731
    return (f"profile {profile.name}; Full PSNR {fmt(h['recon_full_psnr'], 2)} dB, RR w/ PF "
            f"{fmt(h['loc_rr_pf'], 1, 100)} %, navigation success {fmt(h['nav_success'], 1, 100)} %, "
            f"localization {fmt(h['loc_ms'], 1)} ms -> {REPORTS}/README.md")


def render(metrics_file: Path, out_dir: Path, proposed: str = "true_true") -> None:
    """Render the tables and README from a metrics file (the ``--from-metrics`` mode)."""
    details = Path(metrics_file).with_name(DETAILS_FILE)
    if Path(metrics_file).name == METRICS_FILE and details.is_file():  # the headline-only metrics: its details
        metrics_file = details
    try:
        metrics = json.loads(Path(metrics_file).read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise DataError(f"{metrics_file}: cannot read the metrics: {err}") from err
    render_from_metrics(metrics, out_dir, proposed)


if __name__ == "__main__":
    parser = stage_parser("report", __doc__)
    parser.add_argument("--from-metrics", type=Path,
                        help="render from this details.json (given a metrics.json: the details.json beside it)")
    parser.add_argument("--out", type=Path, default=REPORTS, help="output folder of --from-metrics")
    parser.add_argument("--proposed", default="true_true", help="recon variant of the proposed model (--from-metrics)")
    args = parser.parse_args()
    if args.from_metrics is None:
        run_stage("report", main, __doc__, argv=[])
    else:
        try:
            render(args.from_metrics, args.out, args.proposed)
        except (DataError, ValueError) as err:
            print(f"report: error: {err}", file=sys.stderr)
            sys.exit(2)
        print(f"report: rendered {args.from_metrics} into {args.out}")
