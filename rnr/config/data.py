"""Scene selection, the embedded synthetic scenes and the resize stage."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rnr.config.fields import param, section


@dataclass
class SplitConfig:
    """Where the scenes of one split (train or test) come from."""

    source: Literal["synthetic", "scannet"] = param("synthetic", "synthetic (embedded, generated) or scannet (a ScanNet copy)")
    root: str = param("", "ScanNet root holding <scene>/<scene>.sens or <scene>/{color,depth,pose,intrinsic}; unused for synthetic")
    scenes: int | list[str] = param(2, "a scene count (synthetic: generated; scannet: drawn with the seed from split_list), or explicit ScanNet scene names")
    split_list: Literal["train", "val", "test"] = param("train", "official ScanNet split list a scene count is drawn from")
    up: Literal["z", "auto"] = param("z", "world up axis: z (already z-up, as ScanNet) or auto (estimate gravity from depth and trajectory)")
    max_frames: int = param(0, "keep at most this many frames per scene, evenly strided (0 = all)", ge=0)


@dataclass
class RealSceneConfig:
    """One real RGB-D test scene in ScanNet's layout (``eval_real``): ``<root>/<scene>/{color,depth,pose,intrinsic}``
    or ``<root>/<scene>/<scene>.sens``. Never a training scene."""

    root: str = param("", "folder holding the scene folder (relative paths: from the repository root)")
    scene: str = param("", "the scene folder's name (unique within data.real; names the stage's outputs and metrics)")
    up: Literal["auto", "z"] = param("auto", "world up axis: auto (estimate gravity from depth and trajectory: real worlds are rarely z-up) or z (already z-up)")


REAL_FIXTURES = [
    RealSceneConfig(root="../shared/fixtures/scannet_sun3d_studyroom/export", scene="scene_sun3d_studyroom"),
    RealSceneConfig(root="../shared/fixtures/hololens_office/export", scene="hololens_office"),
]
"""The default ``data.real``: the shared real fixtures beside the clone (SUN3D, 50 frames; HoloLens 2, 373 frames)."""


@dataclass
class DataConfig:
    """Scene selection for the training and test splits, and the real test scenes."""

    train: SplitConfig | list[SplitConfig] = section(lambda: SplitConfig(scenes=24, split_list="train"), "training scenes: one source, or a list of sources trained on together (e.g. the synthetic scenes and a ScanNet-layout folder of your own sequences; at most one synthetic)")
    test: SplitConfig = section(lambda: SplitConfig(scenes=6, split_list="test"), "test scenes")
    real: list[RealSceneConfig] = param(REAL_FIXTURES, "real RGB-D test scenes in ScanNet's layout, each {root, scene, up}, evaluated by eval_real (Tables I and II); at least one, never one of the training scenes")
    skip_bad_frames: bool = param(False, "count and skip frames whose files are missing or corrupt instead of stopping with an error")

    def sources(self, split_name: str) -> list[SplitConfig]:
        """The sources of split ``split_name`` (``train`` or ``test``) as a list: one, or ``data.train``'s list."""
        split = getattr(self, split_name)
        return list(split) if isinstance(split, list) else [split]

    def listed_scenes(self, split_name: str) -> list[str]:
        """The ScanNet-layout scene names the split's sources list by name (a drawn count is known only after
        ``prepare_data``), in order, repeats kept."""
        return [n for s in self.sources(split_name) if s.source == "scannet" and isinstance(s.scenes, list)
                for n in s.scenes]


@dataclass
class SyntheticConfig:
    """The embedded procedural indoor scenes (written in ScanNet's export layout)."""

    frames_per_scene: int = param(200, "frames rendered along each scene's camera trajectory", ge=2)
    width: int = param(640, "image width in pixels (colour and depth share the camera)", ge=16)
    height: int = param(480, "image height in pixels", ge=16)
    fx: float = param(577.591, "focal length in pixels (ScanNet-like depth intrinsics)", gt=0)
    fy: float = param(577.591, "focal length in pixels", gt=0)
    cx: float = param(318.905, "principal point x in pixels", ge=0)
    cy: float = param(242.684, "principal point y in pixels", ge=0)
    min_rooms: int = param(1, "fewest rooms per scene", ge=1, le=6)
    max_rooms: int = param(3, "most rooms per scene", ge=1, le=6)
    step_m: float = param(0.12, "camera travel between consecutive frames in metres", gt=0)
    camera_height_min: float = param(1.0, "lowest camera height above the floor in metres", gt=0)
    camera_height_max: float = param(1.7, "highest camera height above the floor in metres", gt=0)
    robot_camera_share: float = param(0.0, "share of the synthetic training scenes recorded from a robot-mounted camera instead (height robot_camera_height_min..max): the last round(share x scenes) of the train split; test scenes stay hand-held like ScanNet's", ge=0, le=1)
    robot_camera_height_min: float = param(0.35, "lowest robot-mounted camera height above the floor in metres (a Jackal's Kinect: 0.45)", gt=0)
    robot_camera_height_max: float = param(0.55, "highest robot-mounted camera height above the floor in metres", gt=0)
    tilt_jitter_deg: float = param(4.0, "standard deviation of roll and pitch jitter in degrees", ge=0)
    max_depth_m: float = param(6.0, "sensor range: depth beyond it reads 0 (invalid)", gt=0)
    depth_noise: float = param(0.0019, "depth noise std is depth_noise * z^2 (metres), Kinect-like", ge=0)
    edge_hole_prob: float = param(0.5, "probability that a pixel on a depth discontinuity reads 0", ge=0, le=1)
    invalid_pose_fraction: float = param(0.01, "fraction of frames written with a -inf pose, as real ScanNet has", ge=0, lt=1)
    jpeg_quality: int = param(90, "JPEG quality of the colour images", ge=1, le=100)
    workers: int = param(2, "processes generating scenes in parallel", ge=1)


@dataclass
class ResizeConfig:
    """Resizing to a common focal length and alignment to a z-up, floor-at-0 world."""

    focal: float = param(128.0, "target focal length fx = fy in pixels (the paper's 128)", gt=0)
    crop_px: int = param(2, "pixels cropped from every border after resizing (invalid borders)", ge=0)
    max_depth_m: float = param(10.0, "depth beyond this range is set invalid (0)", gt=0)
    map_fraction: float = param(0.1, "fraction of frames, uniformly sampled, used later to build maps", gt=0, le=1)
    gravity_frames: int = param(60, "frames used to estimate gravity and the floor height", ge=1)
    floor_range_m: float = param(3.0, "only depth nearer than this is used to find the floor (far depth bends)", gt=0)
    workers: int = param(2, "processes resizing scenes in parallel", ge=1)
