"""DVC stage ``replay_jackal``: from each environment's mapping bag build RNR-Map++ (and the original
RNR-Map for the baseline) and the occupancy map; then replay the recorded drive with its wheel odometry
through the online localizer (RNR-Map++ with the particle filter), through the correlation localizer
alone, and through RNR-Nav's own localization (``rnr_nav_check`` of Table III: the start check locates
the first frame like a goal image and the filter starts there; the filter also weighs each frame's
depth on the occupancy map).  A real Jackal's bags take the same path: put them under
data/bags/<env>_mapping/bag and <env>_drive/bag and name their topics in ``bags``."""

import time
from pathlib import Path

from rnr.config import Config, to_dict
from rnr.io.atomic import atomic_write_json
from rnr.model import load_variants
from rnr.navigation.replay import replay_environments, replay_summary
from stages._common import run_stage

BAGS = Path("data/bags")
LOCALIZER = Path("models/localizer/proposed.pt")
OUT = Path("data/jackal")
FIGURE = Path("reports/figures/replay_jackal.png")
METRICS = Path("reports/replay.json")


def main(cfg: Config) -> str:
    t0 = time.perf_counter()
    out = replay_environments(cfg, load_variants(cfg), BAGS, LOCALIZER, OUT, FIGURE)
    atomic_write_json(METRICS, {"replay": out, "inference": to_dict(cfg.inference),
                                "seconds": round(time.perf_counter() - t0, 1)})
    return replay_summary(out)


if __name__ == "__main__":
    run_stage("replay_jackal", main, __doc__)
