"""A real robot log end to end: a real RGB-D scene recorded as a robot's ROS 2 bag, and its replay."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rnr.config.fields import param, section
from rnr.config.navigation import BagsConfig


@dataclass
class RealBagRecordConfig:
    """``record_real_bag``: a ScanNet-layout scene written as a robot would have recorded it.

    The wheel odometry integrates the scene's true planar motion (in the floor plane, gravity estimated from
    its depth), each step's travel scaled by ``1 + odometry_scale_error``, its turn off by
    ``odometry_yaw_drift_deg_per_m`` per metre travelled, plus Gaussian noise per frame (seeded by
    ``data_seed``)."""

    scene_root: str = param("../shared/fixtures/hololens_office/export", "dvc.yaml: the ScanNet root holding the scene (export folder or .sens), relative to the repository; a test scene, never trained on")
    scene: str = param("hololens_office", "dvc.yaml: the scene's name under scene_root (the stage gets scene_root/scene)")
    max_frames: int = param(0, "record the scene's first this many frames (0 = all)", ge=0)
    rate_hz: float = param(10.0, "frames per second of the log (the stamps' spacing)", gt=0)
    colour: Literal["rgb8", "bgr8", "jpeg"] = param("jpeg", "colour as sensor_msgs/Image rgb8 | bgr8, or jpeg: sensor_msgs/CompressedImage (image_transport's compressed)")
    jpeg_quality: int = param(90, "JPEG quality of compressed colour", ge=1, le=100)
    depth_encoding: Literal["16UC1", "32FC1"] = param("16UC1", "depth as sensor_msgs/Image 16UC1 millimetres | 32FC1 metres")
    depth_scale: float = param(0.5, "depth image size / the colour's (1 = registered at the colour's size; else its own CameraInfo on topics.depth_camera_info_topic)", gt=0, le=1)
    odometry_scale_error: float = param(0.02, "wheel odometry: systematic relative error of the reported travel (0.02: 2 % too far)", gt=-1, lt=1)
    odometry_yaw_drift_deg_per_m: float = param(1.0, "wheel odometry: systematic heading drift, degrees per metre travelled")
    odometry_noise_xy: float = param(0.01, "wheel odometry: std of the noise on each frame's travel, metres per axis", ge=0)
    odometry_noise_yaw_deg: float = param(0.5, "wheel odometry: std of the noise on each frame's turn, degrees", ge=0)


@dataclass
class RealBagReplayConfig:
    """``replay_real_bag``: map from the log's first part, localize along the rest (Table II's methods)."""

    map_share: float = param(0.3, "the log's first this share of frames builds the maps (resize.map_fraction of them, uniformly); the rest is localized as one sequence with the bag's odometry", gt=0, lt=1)


REAL_BAG_TOPICS = BagsConfig(
    rgb_topic="/camera/color/image_raw/compressed", depth_topic="/camera/depth/image_rect_raw",
    camera_info_topic="/camera/color/camera_info", depth_camera_info_topic="/camera/depth/camera_info",
    odom_topic="/odom", pose_topic="/slam/camera_pose")
"""A user's topic names (a RealSense-style driver with image_transport's compressed colour)."""


@dataclass
class RealBagConfig:
    """A real scene as a robot's ROS 2 bag (``record_real_bag``) and its replay (``replay_real_bag``)."""

    topics: BagsConfig = param(REAL_BAG_TOPICS, "the log's topics: written by record_real_bag, read by replay_real_bag (name your robot's here)")
    record: RealBagRecordConfig = section(RealBagRecordConfig, "the scene recorded as a robot's log")
    replay: RealBagReplayConfig = section(RealBagReplayConfig, "the replay of the log")
