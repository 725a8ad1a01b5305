"""DVC stage ``resize``: frames at fx = fy = focal, in a z-up world with the floor at z = 0."""

import json
from pathlib import Path

from rnr.config import Config
from rnr.data.resize import resize_all
from rnr.io.atomic import atomic_write_json
from stages._common import run_stage

MANIFEST = Path("data/prepared/manifest.json")
OUT = Path("data/resized")
METRICS = Path("reports/stages/resize.json")


def main(cfg: Config) -> str:
    index = resize_all(cfg, json.loads(MANIFEST.read_text()), OUT)
    sizes = sorted({tuple(s["size"]) for split in index["splits"].values() for s in split["scenes"]})
    metrics = dict(index["summary"], image_sizes=[list(s) for s in sizes])
    atomic_write_json(METRICS, metrics)
    size_text = ", ".join(f"{w}x{h}" for w, h in sizes)
    return (f"{metrics['scenes']} scenes, {metrics['frames']} frames at f={cfg.resize.focal:g} "
            f"({size_text}) in {metrics['seconds']} s")


if __name__ == "__main__":
    run_stage("resize", main, __doc__)
