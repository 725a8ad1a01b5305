"""DVC stage ``navigate``: Table III in simulation.  Every ordered pair of landmarks of the Laboratory
(20) and the Corridor (12) as start and goal image, for RNR-Nav and for RNR-Map w/ Optim., on the maps
``replay_jackal`` built from the mapping bags.  Each episode is written as a Jackal bag
(data/episodes/<method>/<env>/<start>__<goal>/bag) with its online estimates beside it."""

import time
from pathlib import Path

from rnr.config import Config
from rnr.io.atomic import atomic_write_json
from rnr.localization.net import load_localization_nets
from rnr.model import load_variants
from rnr.navigation.navigation_suite import run_table3, table3_summary
from stages._common import paths, run_stage

ARGUMENTS = paths("maps", "autoencoders", "localizers", "episodes", "figures", "metrics")


def main(cfg: Config, maps: Path, autoencoders: Path, localizers: Path, episodes: Path, figures: Path,
         metrics: Path) -> str:
    t0 = time.perf_counter()
    nets = load_localization_nets(localizers, cfg.localizer)
    out = run_table3(cfg, load_variants(cfg, models_dir=autoencoders), nets, maps, episodes, figures)
    atomic_write_json(metrics, out | {"seconds": round(time.perf_counter() - t0, 1)})
    return table3_summary(out["navigation"])


if __name__ == "__main__":
    run_stage("navigate", main, __doc__, ARGUMENTS)
