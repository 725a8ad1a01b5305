# CI smoke profile: a couple of tiny synthetic scenes; every stage runs in seconds.
# Applied with `python -m rnr.config apply configs/smoke.yaml` (deep-merged into params.yaml).
data:
  train:
    scenes: 2
  test:
    scenes: 1
synthetic:
  frames_per_scene: 24
  width: 320
  height: 240
  fx: 288.796
  fy: 288.796
  cx: 159.453
  cy: 121.342
  max_rooms: 2
  step_m: 0.2
resize:
  gravity_frames: 20
model:
  encoder:
    width: 16
  renderer:
    layers: 2
    width: 16
    samples: 8
train_autoencoder:
  steps: 6
  rays: 128
  clip_frames: 4
  checkpoint_every: 3
eval_recon:
  full_stride: 6
  lpips: false
localizer:
  window: 16
  rotations: 12
  feature_dim: 4
  unet_width: 8
  head_width: 4
train_localizer:
  steps: 4
  batch: 2
  checkpoint_every: 2
  query_pool: 4
  eval_queries: 1
eval_localization:
  frame_stride: 6
  baseline_max_frames: 2
eval_real:
  full_frames: 12
  max_frames: 24
particle_filter:
  particles: 200
loc_nerf:
  max_particles: 40
  min_particles: 20
  batch_pixels: 16
optim:
  iterations: 2
  rays: 32
navigation:
  sim:
    mapping_frames: 40
    max_steps: 8
  planner:
    look_around_steps: 2
real_bag:
  record:
    max_frames: 40   # the HoloLens office's first 40 frames ...
  replay:
    map_share: 0.45  # ... 18 map (fewer misjudge the floor), 22 are localized
bench:
  warmup: 0
  repeats: 1
  max_seconds: 1.0
  min_repeats: 1
  memory: false
  map_sizes: [32, 64]
  rotations: [12]
  particles: [100, 1000]
  frames: [2, 4]
