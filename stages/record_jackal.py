"""DVC stage ``record_jackal``: the simulated Jackal's mapping drives of the laboratory and the corridor,
as ROS 2 bags (data/bags/<kind>_mapping/bag) with each environment's landmarks and occupancy
ground truth (data/bags/<kind>_mapping/environment.json), and the drive the other way round
(data/bags/<kind>_drive/bag, as many frames, its own noise) that ``replay_jackal`` localizes along."""

from pathlib import Path

from rnr.config import Config
from rnr.data.synthetic import NAV_KINDS
from rnr.io.atomic import atomic_write_json
from rnr.navigation.record import record_mapping_run
from stages._common import paths, run_stage

ARGUMENTS = paths("out", "metrics")


def main(cfg: Config, out: Path, metrics: Path) -> str:
    runs = []
    for kind in NAV_KINDS:
        runs.append(record_mapping_run(kind, cfg, cfg.data_seed, out / f"{kind}_mapping"))
        runs.append(record_mapping_run(kind, cfg, cfg.data_seed, out / f"{kind}_drive", reverse=True,
                                       frames=cfg.navigation.sim.mapping_frames, robot_seed=cfg.data_seed + 1000)
                    | {"kind": f"{kind} drive"})
    atomic_write_json(metrics, {"runs": runs})
    return "; ".join(f"{r['kind']}: {r['frames']} frames, {r['travel_m']} m, {r['bag_bytes'] / 1e6:.1f} MB bag "
                     f"in {r['seconds']} s" for r in runs)


if __name__ == "__main__":
    run_stage("record_jackal", main, __doc__, ARGUMENTS)
