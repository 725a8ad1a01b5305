# Default profile: embedded synthetic data, sized for a 2-core CPU.
# Every key is documented in rnr/config/ (`python -m rnr.config show`); unknown keys are errors.
# Overlays: `python -m rnr.config apply configs/smoke.yaml` (CI) or configs/paper.yaml (ScanNet).
data_seed: 0   # scenes, environments and the evaluation's noise
train_seed: 0  # training: initial weights, clips, rays, queries (a seed study varies this)
weight: true   # proposed model: weighted map (eq. 6)
pe: true       # proposed model: positional encoding (eq. 5)
device: auto   # auto: a GPU when one is present, else the CPU

data:
  train:                 # one source, or a list of sources trained on together (README: Your own data)
    source: synthetic    # synthetic | scannet
    root: ''             # ScanNet root (<scene>/<scene>.sens or <scene>/color ...); unused for synthetic
    scenes: 24           # a count, or a list of ScanNet scene names
    split_list: train    # ScanNet list a count is drawn from
    up: z                # z (world already z-up) | auto (estimate gravity)
    max_frames: 0        # 0 = all frames
  test:
    source: synthetic
    root: ''
    scenes: 6
    split_list: test
    up: z
    max_frames: 0
  skip_bad_frames: false # true: count and skip corrupt/missing frame files instead of failing
  real:                  # real RGB-D test scenes in ScanNet's layout (<root>/<scene>/{color,depth,pose,intrinsic} or <scene>.sens): eval_real
    - root: ../shared/fixtures/scannet_sun3d_studyroom/export   # from the repository root: the shared fixtures beside the clone
      scene: scene_sun3d_studyroom                              # SUN3D, 50 frames
      up: auto                                                  # auto: estimate gravity (real worlds are rarely z-up)
    - root: ../shared/fixtures/hololens_office/export
      scene: hololens_office                                    # HoloLens 2, 373 frames, y-up world
      up: auto

synthetic:
  frames_per_scene: 200
  width: 640
  height: 480
  fx: 577.591
  fy: 577.591
  cx: 318.905
  cy: 242.684
  min_rooms: 1
  max_rooms: 3
  step_m: 0.12
  camera_height_min: 1.0
  camera_height_max: 1.7
  robot_camera_share: 0.0        # e.g. 0.25: the last quarter of the training scenes with the camera at a robot's height (docs/studies/tried-and-not-adopted.md)
  robot_camera_height_min: 0.35
  robot_camera_height_max: 0.55
  tilt_jitter_deg: 4.0
  max_depth_m: 6.0
  depth_noise: 0.0019
  edge_hole_prob: 0.5
  invalid_pose_fraction: 0.01
  jpeg_quality: 90
  workers: 2

resize:
  focal: 128.0           # fx = fy after resizing (the paper's 128)
  crop_px: 2             # border pixels cropped after resizing
  max_depth_m: 10.0
  map_fraction: 0.1      # uniformly sampled frames used to build maps
  gravity_frames: 60
  floor_range_m: 3.0
  workers: 2

model:
  map:
    size: 128            # U = V cells
    cell_size: 0.25      # s, metres
    height_min: -0.1     # registered height band above the floor, metres
    height_max: 2.8
    max_depth_m: 6.0
  encoder:
    latent_dim: 32       # D
    width: 64
    pe_bands: 6          # L in eq. 5
    logit_bound: 5.0     # weight logits bounded to +-5 (beta ratios <= e^10)
    center_logits: false # true: subtract each image's mean raw logit (softmax ignores it; docs/studies/weight-head.md)
    pe_init: shared      # zero: PE stem weights start at 0, RGB-D weights as without PE (docs/studies/pe-what-it-does.md)
    pe_free_dim: 0       # K > 0 (with PE): the first K latent channels from a second, RGB-D-only tower (docs/studies/recon-diagnostics.md 11)
  renderer:
    layers: 4            # GSN: 8 (configs/paper.yaml)
    width: 64            # GSN: 128
    pe_bands: 6          # GSN: 10
    samples: 24          # GSN: 64
    near: 0.1
    far: 6.0
    latent_rms: 1.0      # latents x latent_rms sqrt(D) before FiLM (unit-norm latents are 1/sqrt(D) per dimension)
    composite: rgb       # rgb: colour per sample (NeRF); feature: features composited, decoded after (the original RNR-Map; studies/renderer_design)
    lookup: bilinear     # bilinear: GSN's zero-padded lookup; normalised: over observed cells only, their weight as an input; nearest: the containing cell's latent (studies/renderer_design)
    feature_dim: 32      # composited feature size when composite = feature (the original: 128)
    colour_bands: 0      # B > 0: + a linear colour read-out of the latent per height band (B hats over 0-3 m; studies/renderer_design)

train_autoencoder:
  init: scratch          # scratch: train here; released: install released/autoencoder/ (refused unless trained with these params; README "Released weights")
  steps: 600
  lr: 0.001
  warmup_steps: 0
  lr_final_ratio: 1.0    # 1 = constant lr; < 1: half-cosine decay to this fraction (docs/studies/table1-training-length.md)
  clip_frames: 8         # context frames build the map; the others are unseen targets
  clip_stride: 3
  context_every: 2
  rays: 1024             # per step, half seen / half unseen
  depth_weight: 1.0      # L1(rgb) + 1.0 L1(depth in metres); 0.1 learned almost no geometry (docs/studies/autoencoder-map-use.md)
  grad_clip: 1.0
  logit_lr_scale: 1.0    # weight-logit head's lr / lr; 0.1 keeps it off the tanh bound (docs/studies/weight-head.md)
  logit_l2: 0.0          # L2 penalty on the weight logits: a restoring force against their random walk (docs/studies/weight-head.md)
  height_decorrelation: 0.0 # penalty on the latents' within-cell variance explained by height alone (docs/studies/pe-what-it-does.md)
  surface_colour_weight: 0.0 # L1 of the field's colour at each ray's sensor surface point; 0 = the paper's loss (docs/studies/recon-diagnostics.md)
  free_space_weight: 0.0  # penalty on the rendering weight in front of each ray's sensor surface; 0 = the paper's loss (docs/studies/recon-diagnostics.md 13)
  free_space_margin_m: 0.1 # samples within this of the surface (m along the ray) are not free space
  diagnostics: false      # true: height and colour R² of the latents every step (the report's height_r2*, colour_r2*; ~10 % of a step)
  colour_retention: 0.1   # penalty 1 - R² of a linear colour read-out of the context pixels' latents (docs/studies/colour-retention.md)
  colour_retention_level: pixel # pixel: each pixel's latent; cell: each map cell's mean latent (docs/studies/recon-diagnostics.md 10)
  photometric:             # sim-to-real augmentation of the clips; all 0 = off, the paper's training (studies/sim_to_real)
    exposure_stops: 0.0    # every channel x 2^u, u in +-this (clip frames alike, input and targets)
    white_balance: 0.0     # each channel x 2^u, u in +-this
    gamma: 0.0             # colour^(2^u), u in +-this
    blur_sigma_px: 0.0     # encoder input only: Gaussian blur, sigma in [0, this]
    noise_std: 0.0         # encoder input only: sensor noise, std in [0, this]
    jpeg_quality_min: 0    # encoder input only: JPEG at a quality in [this, 95]; 0 = off
  checkpoint_every: 100
  clips_per_step: 1      # torchrun processes share a step's clips and rays

eval_recon:
  full_stride: 10        # Full set: every 10th frame of each test scene
  max_seen: 0
  lpips: true

localizer:
  window: 32             # query map 32 x 32 cells (8 m), camera at the centre heading +x
  rotations: 36          # R
  feature_dim: 16
  unet_width: 32
  unet_levels: 2
  head_width: 16
  proposed_rotation: weighted  # eq. 8; plain = the original RNR-Map's rotation (ablation; rnr_map is always plain)
  rotate_features: true   # F_q once, then rotate its features (one U-Net pass instead of R)
train_localizer:
  steps: 3000           # 1500 until 2026-12-21 (docs/studies/localizer-training.md)
  lr: 0.001
  warmup_steps: 50       # then a half cosine down to lr_final_ratio * lr
  lr_final_ratio: 0.05
  grad_clip: 1.0         # global gradient-norm clip (0 = none)
  batch: 8
  target_sigma_cells: 1.0
  origin_shift_cells: 8
  key_rotations: 4       # key maps per training scene: as recorded + the world turned by 90, 180, 270 deg
  checkpoint_every: 100
  validate_every: 250    # held-out top-1 into the training history
  query_pool: 96         # training frames per scene with precomputed query maps
  eval_queries: 4        # held-out frames per training scene (train top-1 accuracy)
eval_localization:
  odometry_noise_xy: 0.02      # evaluation: noise on relative ground-truth poses, m per frame
  odometry_noise_yaw_deg: 1.0
  max_frames: 0
  frame_stride: 5              # evaluation sequences: every 5th frame of a test scene
  baseline_max_frames: 20      # Loc-NeRF / optimisation: first 20 of those per scene (rendering is slow)
  success_m: 0.5               # RR threshold

eval_real:                     # Tables I and II on data.real (the pipeline's models; real scenes are never trained on)
  full_frames: 60              # Full set: the largest frame stride leaving >= 60 frames (all frames of a shorter scene)
  max_frames: 0                # 0 = every frame of each real scene

particle_filter:
  particles: 1000
  motion_noise_xy: 0.05
  motion_noise_yaw_deg: 3.0
  temperature: 1.0
  resample_ratio: 0.5          # resample when N_eff < 0.5 N
  alpha_slow: 0.001
  alpha_fast: 0.1
  log_floor: -20.0
  converged_m: 0.5
  estimate: mean               # mean (eq. 9, the paper) | cluster (eq. 9 over the heaviest cluster, as AMCL)
  cluster_cell_m: 0.25
  cluster_yaw_bins: 12

loc_nerf:
  max_particles: 500           # the paper's cap
  particles_per_m2: 20.0
  min_particles: 100
  batch_pixels: 64
  downsample: 4
  power: 4.0                   # w = MSE^-4
  anneal_halve_m: 0.08
  anneal_quarter_m: 0.03
  motion_noise_xy: 0.02
  motion_noise_yaw_deg: 2.0
  jitter_particles: 12
  jitter_m: 0.2
  init_xy_m: 0.5                # known start pose: particles within +-0.5 m, +-20 deg
  init_yaw_deg: 20.0

optim:
  iterations: 10
  lr: 0.02
  rays: 200
  depth_weight: 0.1

navigation:
  robot:
    robot_length: 0.51           # Jackal footprint
    robot_width: 0.43
    robot_height: 0.6            # sim: obstacles with their underside above this (table tops) do not collide
    forward_m: 0.25
    turn_deg: 10.0
    camera_height: 0.45
    camera_pitch_deg: 0.0
  sim:
    actuation_noise_xy: 0.02
    actuation_noise_yaw_deg: 1.0
    odometry_drift: 0.02
    success_m: 0.5
    max_steps: 186           # the look-around included
    mapping_frames: 300
    kinect_width: 640             # simulated Kinect v1 (sim.py renders at the f=128 size)
    kinect_height: 480
    kinect_fx: 525.0
    kinect_fy: 525.0
    kinect_cx: 319.5
    kinect_cy: 239.5
    depth_min_m: 0.5
    depth_max_m: 5.0
    depth_noise: 0.0019
    edge_hole_prob: 0.5
    record_focal: 128.0           # recorded bags at the map focal (525: full VGA)
    mapping_rate_hz: 10.0
    mapping_grid_m: 2.0
  occupancy:
    safety_margin: 0.1
    occupancy_resolution: 0.05
    obstacle_min_height: 0.05     # occupancy height band above the floor
    obstacle_max_height: 0.6
    floor_max_height: 0.03
    occupancy_max_depth_m: 3.0
    obstacle_min_points: 2
    inflate_unknown: true         # conservative safe region
    unknown_hole_max_m2: 0.01    # unknown pockets this small, enclosed by free floor, count as free (depth holes)
  planner:
    local_goal_m: 1.0
    replan_jump_m: 0.5
    stop_m: 0.3
    stop_requires_converged: true  # near the target with an unsettled filter: turn in place (one full turn at most)
    look_around_steps: 36     # a full turn in place before planning, so the filter sees all round
    snap_m: 0.5
    clearance_cost_m: 0.25
    goal_min_confidence: 0.005
  goal_check:
    goal_candidates: 64           # rnr_nav_check: heatmap modes checked against the occupancy map
    goal_scan_points: 400
    goal_scan_sigma_m: 0.1
    goal_scan_kappa: 20.0
    goal_yaw_sweep: true         # rnr_nav_check: each candidate cell also tried at its best-fitting yaw bin
    goal_search: true             # rnr_nav_check: candidates also from a scan search of the whole occupancy map
    goal_search_stride_m: 0.25
    goal_search_yaw_bins: 36
    goal_search_modes: 64
    goal_search_points: 100
    goal_refine_m: 0.25
    goal_refine_deg: 10.0
    goal_min_inliers: 0.5
    goal_min_margin: 1.0          # ... refused as ambiguous when another place (> goal_margin_m) fits within this (nats)
    goal_margin_m: 1.0
    goal_photo: true              # rnr_nav_check: the goal pose must look like the mapping drive's keyframes from there
    goal_photo_points: 400
    goal_photo_min_height: 0.1    # floor points are left out (floors look alike)
    goal_photo_tau: 0.03          # colour tolerance (sim colours are exact; ~0.1 for a real camera)
    goal_photo_depth_tol_m: 0.05  # keyframe depth agreement, x (1 + z)
    goal_photo_nats: 50.0         # share x this is added to a candidate's score
    goal_min_photo: 0.5           # refused (no match) below this confirmed share
    start_check: true             # rnr_nav_check: the first frame is located like the goal; the filter starts there
    start_check_every: 9          # ... tried again every 9 look-around steps (90 degrees) until found
    track_recovery: false         # rnr_nav_check: no particle injection once the start check placed the filter
    track_scan: true              # rnr_nav_check: the filter also weighs the depth on the occupancy map
    track_scan_points: 100
    track_scan_kappa: 20.0

bags:                          # name a real Jackal's topics here to replay its bags unchanged
  rgb_topic: /camera/rgb/image_color
  depth_topic: /camera/depth/image_raw
  camera_info_topic: /camera/rgb/camera_info
  depth_camera_info_topic: ''   # '' = depth registered to colour at its size
  odom_topic: /odometry/filtered  # nav_msgs/Odometry, or /tf (TFMessage) when the robot publishes odometry only as TF
  odom_frame: odom               # odometry from TF: odom_frame -> base_frame
  base_frame: base_link
  pose_topic: /orb_slam3/camera_pose
  tf_static_topic: /tf_static
  max_sync_s: 0.02
  compress: true

real_bag:                      # a real scene as a robot's ROS 2 bag (record_real_bag) and its replay (replay_real_bag)
  topics:                      # name your robot's topics here to replay your own bag (docs/robot-logs.md)
    rgb_topic: /camera/color/image_raw/compressed   # sensor_msgs/Image (rgb8, bgr8) or CompressedImage (jpeg)
    depth_topic: /camera/depth/image_rect_raw       # sensor_msgs/Image 16UC1 mm or 32FC1 m
    camera_info_topic: /camera/color/camera_info
    depth_camera_info_topic: /camera/depth/camera_info  # depth at its own size; '' = registered to colour at its size
    odom_topic: /odom                              # nav_msgs/Odometry, or /tf (TFMessage: odom_frame -> base_frame)
    odom_frame: odom
    base_frame: base_link
    pose_topic: /slam/camera_pose                  # reference poses (the ground truth of the replay)
    tf_static_topic: /tf_static
    max_sync_s: 0.02
    compress: true
  record:
    scene_root: ../shared/fixtures/hololens_office/export  # a real test scene beside the clone; never trained on
    scene: hololens_office
    max_frames: 0                # 0 = all (373)
    rate_hz: 10.0
    colour: jpeg                 # rgb8 | bgr8 | jpeg (CompressedImage)
    jpeg_quality: 90
    depth_encoding: 16UC1        # 16UC1 mm | 32FC1 m
    depth_scale: 0.5             # depth at half the colour's size, with its own CameraInfo
    odometry_scale_error: 0.02   # wheel odometry reports 2 % too much travel ...
    odometry_yaw_drift_deg_per_m: 1.0  # ... drifts 1 degree of heading per metre ...
    odometry_noise_xy: 0.01      # ... and is noisy: metres per frame and axis
    odometry_noise_yaw_deg: 0.5  # degrees per frame
  replay:
    map_share: 0.3               # the first 30 % of the log builds the maps; the rest is localized

inference:               # precision of the trained encoders in build_maps, eval_localization, replay, navigate
  dtype: float32         # float32 | bfloat16 (autocast; about 2x faster F_reg on CPUs with AMX, see bench)
  channels_last: true    # float32 channels-last: 0.77x the encoder time on AVX2 (docs/runtimes.md)

bench:
  warmup: 3
  repeats: 20
  map_sizes: [64, 128, 256, 512]
  rotations: [18, 36, 72]
  particles: [100, 1000, 10000]
  frames: [10, 50, 200]
  encoder_widths: [32, 48, 64]  # encoder alone at these widths: GFLOP per frame and rate against a matmul
  max_seconds: 4.0
  min_repeats: 3
  memory: true
  threads: 0
  gsn_renderer: true           # Loc-NeRF and the optimisation baseline also timed with a GSN-sized renderer (configs/paper.yaml)

runtime:                       # how stages run, not what they compute (no stage lists it as a DVC param)
  scene_cache: 0               # training: scenes kept in memory per process (0 = all read up front; ScanNet: e.g. 16)
