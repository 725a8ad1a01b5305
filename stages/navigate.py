"""DVC stage ``navigate``: Table III in simulation.  Every ordered pair of landmarks of the Laboratory
(20) and the Corridor (12) as start and goal image, for RNR-Nav and for RNR-Map w/ Optim., on the maps
``replay_jackal`` built from the mapping bags.  Each episode is written as a Jackal bag
(data/episodes/<method>/<env>/<start>__<goal>/bag) with its online estimates beside it."""

import time
from pathlib import Path

from rnr.config import Config
from rnr.io.atomic import atomic_write_json
from rnr.model import load_variants
from rnr.navigation.navigation_suite import run_table3, table3_summary
from stages._common import run_stage

MAPS = Path("data/jackal")
EPISODES = Path("data/episodes")
FIGURES = Path("reports/figures")
METRICS = Path("reports/navigation.json")


def main(cfg: Config) -> str:
    t0 = time.perf_counter()
    out = run_table3(cfg, load_variants(cfg), MAPS, EPISODES, FIGURES)
    atomic_write_json(METRICS, out | {"seconds": round(time.perf_counter() - t0, 1)})
    return table3_summary(out["navigation"])


if __name__ == "__main__":
    run_stage("navigate", main, __doc__)
