# Default profile: embedded synthetic data, sized for a 2-core CPU.
# Every key is documented in rnr/config.py (`python -m rnr.config show`); unknown keys are errors.
# Overlays: `python -m rnr.config apply configs/smoke.yaml` (CI) or configs/paper.yaml (ScanNet).
seed: 0
weight: true   # proposed model: weighted map (eq. 6)
pe: true       # proposed model: positional encoding (eq. 5)

data:
  train:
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
  renderer:
    layers: 4            # GSN: 8 (configs/paper.yaml)
    width: 64            # GSN: 128
    pe_bands: 6          # GSN: 10
    samples: 24          # GSN: 64
    near: 0.1
    far: 6.0

train_autoencoder:
  steps: 600
  lr: 0.001
  clip_frames: 8         # context frames build the map; the others are unseen targets
  clip_stride: 3
  context_every: 2
  rays: 1024             # per step, half seen / half unseen
  depth_weight: 0.1      # L1(rgb) + 0.1 L1(depth)
  grad_clip: 1.0
  checkpoint_every: 100

eval_recon:
  full_stride: 10        # Full set: every 10th frame of each test scene
  max_seen: 0
  lpips: true
