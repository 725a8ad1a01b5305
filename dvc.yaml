# The pipeline (see README.md and ../shared/DESIGN.md). Stage scripts are thin: stages/<name>.py
# reads params.yaml strictly and calls one rnr function. Params are tracked by value, code by file.
stages:
  prepare_data:
    desc: Generate the embedded synthetic scenes or select the ScanNet subset; manifest of kept/dropped frames
    cmd: python -m stages.prepare_data
    deps:
      - stages/prepare_data.py
      - stages/_common.py
      - rnr/data/prepare.py
      - rnr/data/synthetic.py
      - rnr/data/synthetic_geometry.py
      - rnr/data/raycast.py
      - rnr/data/textures.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/splits
      - rnr/geometry.py
    params:
      - seed
      - data
      - synthetic
    outs:
      - data/prepared
    metrics:
      - reports/stages/prepare_data.json:
          cache: false
  resize:
    desc: Every kept frame at fx = fy = 128, colour registered to depth, z-up world with the floor at z = 0
    cmd: python -m stages.resize
    deps:
      - data/prepared
      - stages/resize.py
      - stages/_common.py
      - rnr/data/resize.py
      - rnr/data/gravity.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/store.py
      - rnr/geometry.py
    params:
      - resize
    outs:
      - data/resized
    metrics:
      - reports/stages/resize.json:
          cache: false
  train_autoencoder:
    desc: Train encoder + renderer of one Weight x PE variant as an autoencoder (resumes from its checkpoint)
    matrix:
      weight: [true, false]
      pe: [true, false]
    cmd: python -m stages.train_autoencoder ${item.weight} ${item.pe}
    deps:
      - data/resized
      - stages/train_autoencoder.py
      - stages/_variant.py
      - rnr/training
      - rnr/mapping
      - rnr/rendering
      - rnr/reporting/figures.py
    params:
      - seed
      - model
      - train_autoencoder
    outs:
      - models/autoencoder/${item.weight}_${item.pe}.pt
      - checkpoints/autoencoder/${item.weight}_${item.pe}.ckpt:
          cache: false
          persist: true
    metrics:
      - reports/stages/train_autoencoder_${item.weight}_${item.pe}.json:
          cache: false
    plots:
      - reports/figures/loss_${item.weight}_${item.pe}.png:
          cache: false
  build_maps:
    desc: Global maps of the test scenes from their uniformly sampled 10 % frames; F_reg time per frame
    matrix:
      weight: [true, false]
      pe: [true, false]
    cmd: python -m stages.build_maps ${item.weight} ${item.pe}
    deps:
      - data/resized
      - models/autoencoder/${item.weight}_${item.pe}.pt
      - stages/build_maps.py
      - rnr/evaluation/recon.py
      - rnr/mapping
    params:
      - model
    outs:
      - data/maps/${item.weight}_${item.pe}
    metrics:
      - reports/stages/build_maps_${item.weight}_${item.pe}.json:
          cache: false
  eval_recon:
    desc: Render the Seen and Full test frames from the maps; PSNR, SSIM (scikit-image), LPIPS when available
    matrix:
      weight: [true, false]
      pe: [true, false]
    cmd: python -m stages.eval_recon ${item.weight} ${item.pe}
    deps:
      - data/resized
      - data/maps/${item.weight}_${item.pe}
      - models/autoencoder/${item.weight}_${item.pe}.pt
      - stages/eval_recon.py
      - rnr/evaluation/recon.py
      - rnr/rendering
    params:
      - model
      - eval_recon
    outs:
      - data/recon_samples/${item.weight}_${item.pe}.npz
    metrics:
      - reports/stages/eval_recon_${item.weight}_${item.pe}.json:
          cache: false
  recon_report:
    desc: Table I (reports/tables/recon.md, .tex), recon metrics, reconstruction and weight-map figures
    cmd: python -m stages.recon_report
    deps:
      - reports/stages/eval_recon_true_true.json
      - reports/stages/eval_recon_true_false.json
      - reports/stages/eval_recon_false_true.json
      - reports/stages/eval_recon_false_false.json
      - reports/stages/build_maps_true_true.json
      - reports/stages/build_maps_true_false.json
      - reports/stages/build_maps_false_true.json
      - reports/stages/build_maps_false_false.json
      - data/recon_samples/true_true.npz
      - data/recon_samples/false_false.npz
      - models/autoencoder/true_true.pt
      - data/resized
      - stages/recon_report.py
      - rnr/reporting
    params:
      - model
    outs:
      - reports/tables/recon.md:
          cache: false
      - reports/tables/recon.tex:
          cache: false
    metrics:
      - reports/recon.json:
          cache: false
    plots:
      - reports/figures/recon_samples.png:
          cache: false
      - reports/figures/weight_maps.png:
          cache: false
