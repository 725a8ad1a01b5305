"""DVC stage ``prepare_data``: select/generate the scenes and write the frame manifest."""

from pathlib import Path

from rnr.config import Config
from rnr.data.prepare import prepare_data
from rnr.io.atomic import atomic_write_json
from stages._common import paths, run_stage

ARGUMENTS = paths("out", "metrics")


def main(cfg: Config, out: Path, metrics: Path) -> str:
    summary = prepare_data(cfg, out)["summary"]
    atomic_write_json(metrics, summary)
    parts = [f"{s}: {summary[s]['scenes']} scenes, {summary[s]['frames_kept']} frames kept, "
             f"{sum(summary[s]['frames_dropped'].values())} dropped" for s in ("train", "test")]
    if "synthetic_frames_per_s" in summary:
        parts.append(f"generator {summary['synthetic_frames_per_s']} frames/s")
    return "; ".join(parts) + f" ({summary['seconds']} s)"


if __name__ == "__main__":
    run_stage("prepare_data", main, __doc__, ARGUMENTS)
