"""RNR-Nav in simulation and the ROS 2 bag topics."""

from __future__ import annotations

from dataclasses import dataclass

from rnr.config.fields import param, section


@dataclass
class RobotConfig:
    """The robot: the Jackal's footprint, its actions and its camera mount (Section IV-C)."""

    robot_length: float = param(0.51, "Jackal footprint length, metres", gt=0)
    robot_width: float = param(0.43, "Jackal footprint width, metres", gt=0)
    robot_height: float = param(0.6, "sim: the Jackal with its Kinect mount is this tall; obstacles whose underside is higher (table tops) do not collide, metres (keep obstacle_max_height at or above it)", gt=0)
    forward_m: float = param(0.25, "the forward action's travel, metres", gt=0)
    turn_deg: float = param(10.0, "the turn actions' angle, degrees", gt=0)
    camera_height: float = param(0.45, "Kinect mount height above the floor, metres", gt=0)
    camera_pitch_deg: float = param(0.0, "Kinect mount pitch, degrees (up positive)")


@dataclass
class SimConfig:
    """The simulator of Table III: actuation and odometry noise, the simulated Kinect v1, the recorded
    mapping drive, and the episodes' budget and success radius."""

    actuation_noise_xy: float = param(0.02, "std of the actuation noise of a forward step, metres", ge=0)
    actuation_noise_yaw_deg: float = param(1.0, "std of the actuation noise of a step's heading, degrees", ge=0)
    odometry_drift: float = param(0.02, "wheel odometry: relative std of the reported travel and turn", ge=0)
    kinect_width: int = param(640, "sim Kinect v1 image width, pixels", ge=16)
    kinect_height: int = param(480, "sim Kinect v1 image height, pixels", ge=16)
    kinect_fx: float = param(525.0, "sim Kinect v1 focal length fx, pixels", gt=0)
    kinect_fy: float = param(525.0, "sim Kinect v1 focal length fy, pixels", gt=0)
    kinect_cx: float = param(319.5, "sim Kinect v1 principal point x, pixels", ge=0)
    kinect_cy: float = param(239.5, "sim Kinect v1 principal point y, pixels", ge=0)
    depth_min_m: float = param(0.5, "sim Kinect: depth nearer than this reads 0 (invalid), metres", ge=0)
    depth_max_m: float = param(5.0, "sim Kinect: depth beyond this reads 0 (invalid), metres", gt=0)
    depth_noise: float = param(0.0019, "sim Kinect: depth noise std is depth_noise * z^2, metres", ge=0)
    edge_hole_prob: float = param(0.5, "sim Kinect: probability that a pixel on a depth discontinuity reads 0", ge=0, le=1)
    mapping_frames: int = param(300, "frames of the recorded mapping drive of each environment", ge=10)
    record_focal: float = param(128.0, "focal length of the images in the recorded bags (128: at the map focal, 156x117; 525: full VGA)", gt=0)
    mapping_rate_hz: float = param(10.0, "frame rate of the recorded mapping drive (message stamps)", gt=0)
    mapping_grid_m: float = param(2.0, "mapping drive: spacing of the viewpoints it visits (it turns a full circle at each), metres", gt=0)
    success_m: float = param(0.5, "an episode succeeds when the robot stops within this of the goal, metres", gt=0)
    max_steps: int = param(186, "actions per episode before it counts as a failure (the look-around included)", ge=1)


@dataclass
class OccupancyConfig:
    """The occupancy map from depth, and the safe region around obstacles."""

    occupancy_resolution: float = param(0.05, "occupancy grid cell, metres", gt=0)
    safety_margin: float = param(0.1, "obstacles are inflated by the robot radius plus this, metres", ge=0)
    obstacle_min_height: float = param(0.05, "occupancy: points higher than this above the floor are obstacles, metres", gt=0)
    obstacle_max_height: float = param(0.6, "occupancy: ... up to this height (the Jackal with its Kinect mount), metres", gt=0)
    floor_max_height: float = param(0.03, "occupancy: points within this of the floor mark their cell free, metres", gt=0)
    occupancy_max_depth_m: float = param(3.0, "occupancy: only depth nearer than this is used (Kinect noise grows as z^2), metres", gt=0)
    obstacle_min_points: int = param(2, "occupancy: a cell is an obstacle when at least this many points fall in the height band", ge=1)
    inflate_unknown: bool = param(True, "safe region: unknown cells are inflated like obstacles (conservative); false: only unknown cells themselves are unsafe")
    unknown_hole_max_m2: float = param(0.01, "safe region: an unknown pocket up to this area whose every neighbour cell is free (a hole in the seen floor: depth dropouts, sparse coverage) counts as free; pockets touching an obstacle or the grid's edge stay unknown; 0 = none, m^2", ge=0)


@dataclass
class PlannerConfig:
    """RNR-Nav's navigation module: local goals, replanning, the look-around and the stop rule (the paper's)."""

    local_goal_m: float = param(1.0, "local goal this far along the planned path, metres", gt=0)
    replan_jump_m: float = param(0.5, "replan when the pose estimate jumps by more than this, metres", gt=0)
    stop_m: float = param(0.30, "stop when the estimated distance to the target is below this, metres", gt=0)
    stop_requires_converged: bool = param(True, "STOP only on a converged estimate (Estimate.converged); near the target with an unconverged one the robot turns in place, for at most a full turn, until it settles")
    look_around_steps: int = param(36, "global localization: the robot first turns in place (LEFT) this many steps, a full turn at 10 degrees, so the filter sees all round before it plans (0 = drive at once)", ge=0)
    snap_m: float = param(0.5, "planner: start and goal snap to the nearest safe cell within this; farther means no path, metres", ge=0)
    clearance_cost_m: float = param(0.25, "planner: cells closer than this beyond the safe radius cost up to 3x, keeping paths off the margin's edge, metres", ge=0)
    goal_min_confidence: float = param(0.005, "set_goal raises GoalNotFound when locate_goal's confidence (heatmap mass within 0.5 m and one yaw bin of its peak) is below this; a flat heatmap over ~400 cells gives ~0.002, the default run's goal images 0.007-0.08", ge=0)


@dataclass
class GoalCheckConfig:
    """``rnr_nav_check`` (beyond the paper): the goal and start images checked against the occupancy map and
    the mapping drive's keyframes, and the filter weighing each frame's depth."""

    goal_candidates: int = param(64, "rnr_nav_check: heatmap modes (non-maximum suppressed) checked against the occupancy map for the goal pose", ge=1)
    goal_scan_points: int = param(400, "rnr_nav_check: at most this many obstacle-band and this many floor points of the goal depth", ge=1)
    goal_scan_sigma_m: float = param(0.1, "rnr_nav_check: likelihood field std of an obstacle point's distance to the nearest occupied cell, metres", gt=0)
    goal_scan_kappa: float = param(20.0, "rnr_nav_check: the scan log-likelihood is divided by this (neighbouring pixels are not independent)", gt=0)
    goal_yaw_sweep: bool = param(True, "rnr_nav_check: each candidate's cell is also tried at every heatmap yaw bin, and the one its depth fits best joins the candidates (the heatmap places a goal image's cell far better than its yaw)")
    goal_search: bool = param(True, "rnr_nav_check: candidates also from an exhaustive search of the goal depth on the occupancy map (every free cell on a goal_search_stride_m grid at goal_search_yaw_bins yaws), for goal images whose heatmap misses the place (little valid depth: Laboratory plant_pillar)")
    goal_search_stride_m: float = param(0.25, "rnr_nav_check search: grid spacing of the searched cells, metres (candidates then refine within goal_refine_m)", gt=0)
    goal_search_yaw_bins: int = param(36, "rnr_nav_check search: yaws tried per cell", ge=1)
    goal_search_modes: int = param(64, "rnr_nav_check search: best poses (non-maximum suppressed within two strides and two yaw bins) added to the candidates", ge=1)
    goal_search_points: int = param(100, "rnr_nav_check search: the scan thinned to at most this many obstacle and this many floor points while searching", ge=1)
    goal_refine_m: float = param(0.25, "rnr_nav_check: each candidate is refined on a grid within this, then 0.4 x this, metres", ge=0)
    goal_refine_deg: float = param(10.0, "rnr_nav_check: ... and within this yaw, degrees", ge=0)
    goal_min_inliers: float = param(0.5, "rnr_nav_check: GoalNotFound when fewer than this share of the goal depth's points fit the occupancy map at the chosen pose", ge=0, le=1)
    goal_min_margin: float = param(1.0, "rnr_nav_check: GoalNotFound (ambiguous) when a candidate farther than goal_margin_m scores within this many nats of the chosen one (0 = never)", ge=0)
    goal_margin_m: float = param(1.0, "rnr_nav_check: candidates farther than this from the chosen goal count as another place, metres", gt=0)
    goal_photo: bool = param(True, "rnr_nav_check: the goal pose must also look like the mapping drive's keyframes from there (rnr/navigation/keyframes.py); false: geometry alone")
    goal_photo_points: int = param(400, "rnr_nav_check keyframe check: at most this many goal pixels above goal_photo_min_height", ge=1)
    goal_photo_min_height: float = param(0.1, "rnr_nav_check keyframe check: only goal points higher than this above the floor count (floors look alike), metres")
    goal_photo_tau: float = param(0.03, "rnr_nav_check keyframe check: a keyframe confirms a point whose colour differs by at most this (mean abs over RGB in [0, 1]; the simulator's colours are exact, real cameras need ~0.1)", gt=0, le=1)
    goal_photo_depth_tol_m: float = param(0.05, "rnr_nav_check keyframe check: a keyframe sees a point when its depth agrees within this x (1 + z), metres", gt=0)
    goal_photo_nats: float = param(50.0, "rnr_nav_check: the photometric share (0-1) times this is added to a candidate's log-probability + scan log-likelihood, nats", ge=0)
    goal_min_photo: float = param(0.5, "rnr_nav_check: GoalNotFound (no match) when less than this share of the goal's points is confirmed by a keyframe at the chosen pose", ge=0, le=1)
    start_check: bool = param(True, "rnr_nav_check: the first frame is located like the goal image (occupancy and keyframe check) and the filter starts around that pose; false, or when it is not found: the filter starts from its heatmap")
    start_check_every: int = param(9, "rnr_nav_check: while the start is not found (ambiguous, no match), the start check is tried again every this many look-around steps (9: every 90 degrees; 0: the first frame only)", ge=0)
    track_recovery: bool = param(False, "rnr_nav_check: once the start check has placed the filter, it still injects particles drawn from the heatmap when the likelihood drops (kidnapped-robot recovery); false: it does not, as ROS AMCL by default (recovery_alpha_* = 0); an unlocated start keeps recovery on")
    track_scan: bool = param(True, "rnr_nav_check: the particle filter also weighs each frame's depth on the occupancy map's likelihood field (false: the goal check alone)")
    track_scan_points: int = param(100, "rnr_nav_check tracking: at most this many obstacle-band and this many floor points per frame", ge=1)
    track_scan_kappa: float = param(20.0, "rnr_nav_check tracking: the frame's scan log-likelihood is divided by this", gt=0)


@dataclass
class NavigationConfig:
    """RNR-Nav in simulation (Section IV-C, Table III), by what each part configures: a stage depends on the
    subsections it reads (``record_jackal`` on ``navigation.robot`` and ``navigation.sim`` only)."""

    robot: RobotConfig = section(RobotConfig, "the robot and its camera mount")
    sim: SimConfig = section(SimConfig, "the simulator, its Kinect, the mapping drive and the episodes")
    occupancy: OccupancyConfig = section(OccupancyConfig, "the occupancy map and the safe region")
    planner: PlannerConfig = section(PlannerConfig, "RNR-Nav's planner and stop rule")
    goal_check: GoalCheckConfig = section(GoalCheckConfig, "the goal check of rnr_nav_check (beyond the paper)")


@dataclass
class BagsConfig:
    """ROS 2 bag topics (a real Jackal's bags are read unchanged by naming its topics here)."""

    rgb_topic: str = param("/camera/rgb/image_color", "colour topic: sensor_msgs/msg/Image (rgb8 or bgr8) or sensor_msgs/msg/CompressedImage (jpeg)")
    depth_topic: str = param("/camera/depth/image_raw", "sensor_msgs/msg/Image depth topic (16UC1 mm or 32FC1 m)")
    camera_info_topic: str = param("/camera/rgb/camera_info", "sensor_msgs/msg/CameraInfo topic of the colour camera")
    depth_camera_info_topic: str = param("", "sensor_msgs/msg/CameraInfo of the depth camera when depth has its own size or intrinsics (same optical centre as colour); '' = depth registered to colour at its size")
    odom_topic: str = param("/odometry/filtered", "wheel odometry: a nav_msgs/msg/Odometry topic, or the tf2_msgs/msg/TFMessage topic (/tf) whose odom_frame -> base_frame transforms carry it")
    odom_frame: str = param("odom", "odometry from TF: the parent frame of the odometry transform")
    base_frame: str = param("base_link", "odometry from TF: the robot's frame (the transform's child frame)")
    pose_topic: str = param("/orb_slam3/camera_pose", "geometry_msgs/msg/PoseStamped reference poses (ORB-SLAM3 in the paper)")
    tf_static_topic: str = param("/tf_static", "tf2_msgs/msg/TFMessage static transforms (camera mount)")
    max_sync_s: float = param(0.02, "colour, depth, odometry and pose messages within this many seconds are one frame", gt=0)
    compress: bool = param(True, "zstd-compress the MCAP chunks of written bags (rosbag2 storage compression)")
