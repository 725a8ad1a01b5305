"""DVC stage ``resize``: frames at fx = fy = focal, in a z-up world with the floor at z = 0."""

import json
from pathlib import Path

from rnr.config import Config
from rnr.data.resize import resize_all
from rnr.io.atomic import atomic_write_json
from stages._common import paths, run_stage

ARGUMENTS = paths("manifest", "out", "metrics")


def main(cfg: Config, manifest: Path, out: Path, metrics: Path) -> str:
    index = resize_all(cfg, json.loads(manifest.read_text()), out)
    sizes = sorted({tuple(s["size"]) for split in index["splits"].values() for s in split["scenes"]})
    summary = dict(index["summary"], image_sizes=[list(s) for s in sizes])
    atomic_write_json(metrics, summary)
    size_text = ", ".join(f"{w}x{h}" for w, h in sizes)
    return (f"{summary['scenes']} scenes, {summary['frames']} frames at f={cfg.resize.focal:g} "
            f"({size_text}) in {summary['seconds']} s")


if __name__ == "__main__":
    run_stage("resize", main, __doc__, ARGUMENTS)
