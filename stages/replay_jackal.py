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
from rnr.localization.net import load_localization_nets
from rnr.model import load_variants
from rnr.navigation.replay import replay_environments, replay_summary
from stages._common import paths, run_stage

ARGUMENTS = paths("bags", "autoencoders", "localizers", "out", "figure", "metrics")


def main(cfg: Config, bags: Path, autoencoders: Path, localizers: Path, out: Path, figure: Path,
         metrics: Path) -> str:
    t0 = time.perf_counter()
    nets = load_localization_nets(localizers, cfg.localizer, ("proposed",))
    replay = replay_environments(cfg, load_variants(cfg, models_dir=autoencoders), nets, bags, out, figure)
    atomic_write_json(metrics, {"replay": replay, "inference": to_dict(cfg.inference),
                                "seconds": round(time.perf_counter() - t0, 1)})
    return replay_summary(replay)


if __name__ == "__main__":
    run_stage("replay_jackal", main, __doc__, ARGUMENTS)
