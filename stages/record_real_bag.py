"""DVC stage ``record_real_bag``: a real RGB-D scene (``real_bag.record``: the HoloLens office, a test scene) written
as a robot would have recorded it, a ROS 2 bag (MCAP) on the topics of ``real_bag.topics``: colour (Image or
CompressedImage), depth (16UC1 / 32FC1, at its own resolution with its own CameraInfo), wheel odometry with drift
and noise, the reference poses and the camera mount (``rnr.navigation.scene_to_bag``)."""

from pathlib import Path

from rnr.config import Config
from rnr.io.atomic import atomic_write_json
from rnr.navigation.scene_to_bag import record_scene_bag
from stages._common import paths, run_stage

ARGUMENTS = paths("scene", "out", "metrics")


def main(cfg: Config, scene: Path, out: Path, metrics: Path) -> str:
    run = record_scene_bag(cfg, scene, out)
    atomic_write_json(metrics, run)
    o = run["odometry"]
    return (f"{run['scene']}: {run['frames']} frames ({run['left_out']} without a pose left out), {run['colour']} "
            f"colour {run['colour_size'][0]}x{run['colour_size'][1]}, {run['depth_encoding']} depth "
            f"{run['depth_size'][0]}x{run['depth_size'][1]}; odometry drifts {o['end_error_m']:.2f} m / "
            f"{o['end_error_deg']:.1f} deg over {o['travel_m']:.1f} m; {run['bag_bytes'] / 1e6:.1f} MB bag in "
            f"{run['seconds']} s -> {out}")


if __name__ == "__main__":
    run_stage("record_real_bag", main, __doc__, ARGUMENTS)
