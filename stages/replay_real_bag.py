"""DVC stage ``replay_real_bag``: a real robot's log (the bag ``record_real_bag`` writes, or your own: name its
topics in ``real_bag.topics``) replayed as Table II's localization: RNR-Map and RNR-Map++ maps from the log's first
``real_bag.replay.map_share`` of frames (gravity estimated from their depth), then the rest localized as one sequence
with the bag's wheel odometry, with and without the particle filter (``rnr.navigation.real_bag``)."""

import time
from pathlib import Path

from rnr.config import Config, to_dict
from rnr.io.atomic import atomic_write_json
from rnr.localization.net import load_localization_nets
from rnr.model import load_variants
from rnr.navigation.real_bag import read_log, replay_log, replay_summary
from stages._common import paths, run_stage

ARGUMENTS = paths("bag", "autoencoders", "localizers", "out", "figure")


def main(cfg: Config, bag: Path, autoencoders: Path, localizers: Path, out: Path, figure: Path) -> str:
    t0 = time.perf_counter()
    frames = read_log(bag, cfg)  # first: a wrong topic name stops before the models load
    models = load_variants(cfg, models_dir=autoencoders)
    nets = load_localization_nets(localizers, cfg.localizer)
    result = replay_log(cfg, models, nets, frames, str(bag), figure)
    seconds = round(time.perf_counter() - t0, 1)
    atomic_write_json(out, result | {"inference": to_dict(cfg.inference), "seconds": seconds})
    return replay_summary(result)


if __name__ == "__main__":
    run_stage("replay_real_bag", main, __doc__, ARGUMENTS)
