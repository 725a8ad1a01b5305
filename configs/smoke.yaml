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
