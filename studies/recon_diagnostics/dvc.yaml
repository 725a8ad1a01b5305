# Reconstruction diagnostics (studies/README.md): `dvc repro studies/recon_diagnostics/dvc.yaml` from the repository
# root. Every stage runs from the repository root (wdir: ../..), reads the main params.yaml and data/resized; the
# band counts, cell sizes, step counts and the overfit scene are studies/recon_diagnostics/params.yaml's.
stages:
  ceiling:
    desc: Table I's Full frames painted from a per-cell, per-height-band colour table at their true points (no network)
    wdir: ../..
    cmd: >-
      python -m studies.recon_diagnostics.ceiling --resized data/resized
      --metrics studies/recon_diagnostics/results/ceiling.json --table studies/recon_diagnostics/results/ceiling.md
      --figure studies/recon_diagnostics/results/ceiling.png
    deps:
      - data/resized
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/model.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/mapping/__init__.py
      - rnr/mapping/encoder.py
      - rnr/mapping/fusion.py
      - rnr/mapping/height_share.py
      - rnr/mapping/positional.py
      - rnr/mapping/registration.py
      - rnr/mapping/weights.py
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - studies/__init__.py
      - studies/common.py
      - studies/recon_diagnostics/__init__.py
      - studies/recon_diagnostics/band_colours.py
      - studies/recon_diagnostics/ceiling.py
      - studies/recon_diagnostics/figures.py
    params:
      - params.yaml:
          - model.map
          - eval_recon.full_stride
      - studies/recon_diagnostics/params.yaml:
          - bands
          - cell_divisions
    metrics:
      - studies/recon_diagnostics/results/ceiling.json:
          cache: false
    outs:
      - studies/recon_diagnostics/results/ceiling.md:
          cache: false
    plots:
      - studies/recon_diagnostics/results/ceiling.png:
          cache: false
  ceiling_real:
    desc: The ceiling on the real scenes of data.real (eval_real's Full frames painted from their map frames' colour table at their true points)
    wdir: ../..
    # --scene-dir and the scene deps are data.real's folders, in its order (the stage refuses others)
    cmd: >-
      python -m studies.recon_diagnostics.ceiling_real
      --scene-dir ../shared/fixtures/scannet_sun3d_studyroom/export/scene_sun3d_studyroom
      --scene-dir ../shared/fixtures/hololens_office/export/hololens_office
      --metrics studies/recon_diagnostics/results/ceiling_real.json
      --table studies/recon_diagnostics/results/ceiling_real.md --figure studies/recon_diagnostics/results/ceiling_real.png
    deps:
      - ../shared/fixtures/scannet_sun3d_studyroom/export/scene_sun3d_studyroom
      - ../shared/fixtures/hololens_office/export/hololens_office
      - rnr/__init__.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/gravity.py
      - rnr/data/prepare.py
      - rnr/data/raycast.py
      - rnr/data/real.py
      - rnr/data/resize.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/store.py
      - rnr/data/synthetic.py
      - rnr/data/synthetic_geometry.py
      - rnr/data/textures.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/recon.py
      - rnr/geometry.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/mapping
      - rnr/model.py
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - studies/__init__.py
      - studies/common.py
      - studies/recon_diagnostics/__init__.py
      - studies/recon_diagnostics/band_colours.py
      - studies/recon_diagnostics/ceiling.py
      - studies/recon_diagnostics/ceiling_real.py
      - studies/recon_diagnostics/figures.py
    params:
      - params.yaml:
          - model.map
          - data.real
          - data.skip_bad_frames
          - resize
          - eval_real
      - studies/recon_diagnostics/params.yaml:
          - bands
          - cell_divisions
    metrics:
      - studies/recon_diagnostics/results/ceiling_real.json:
          cache: false
    outs:
      - studies/recon_diagnostics/results/ceiling_real.md:
          cache: false
    plots:
      - studies/recon_diagnostics/results/ceiling_real.png:
          cache: false
  oracle_renderer:
    desc: A renderer trained alone on oracle latents (per cell and band, mean colour and occupancy), rendered on the test scenes
    wdir: ../..
    cmd: >-
      python -m studies.recon_diagnostics.oracle_renderer --resized data/resized
      --metrics studies/recon_diagnostics/results/oracle_renderer.json
      --table studies/recon_diagnostics/results/oracle_renderer.md
      --figure studies/recon_diagnostics/results/oracle_renderer.png
    deps:
      - data/resized
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/model.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/mapping
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - rnr/training/__init__.py
      - rnr/training/autoencoder.py
      - rnr/training/checkpoint.py
      - rnr/training/distributed.py
      - rnr/training/photometric.py
      - rnr/training/schedule.py
      - studies/__init__.py
      - studies/common.py
      - studies/recon_diagnostics/__init__.py
      - studies/recon_diagnostics/band_colours.py
      - studies/recon_diagnostics/figures.py
      - studies/recon_diagnostics/oracle_renderer.py
    params:
      - params.yaml:
          - train_seed
          - model
          - train_autoencoder
          - eval_recon.full_stride
      - studies/recon_diagnostics/params.yaml:
          - oracle_bands
          - renderer_steps
          - renderer_variants
    metrics:
      - studies/recon_diagnostics/results/oracle_renderer.json:
          cache: false
    outs:
      - studies/recon_diagnostics/results/oracle_renderer.md:
          cache: false
    plots:
      - studies/recon_diagnostics/results/oracle_renderer.png:
          cache: false
  overfit:
    desc: RNR-Map++ trained on one training scene, rendered on that scene's own frames
    wdir: ../..
    cmd: >-
      python -m studies.recon_diagnostics.overfit --resized data/resized
      --metrics studies/recon_diagnostics/results/overfit.json --figure studies/recon_diagnostics/results/overfit.png
    deps:
      - data/resized
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/model.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/mapping
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - rnr/training/__init__.py
      - rnr/training/autoencoder.py
      - rnr/training/checkpoint.py
      - rnr/training/distributed.py
      - rnr/training/photometric.py
      - rnr/training/schedule.py
      - studies/__init__.py
      - studies/common.py
      - studies/recon_diagnostics/__init__.py
      - studies/recon_diagnostics/figures.py
      - studies/recon_diagnostics/overfit.py
    params:
      - params.yaml:
          - train_seed
          - data_seed
          - weight
          - pe
          - model
          - train_autoencoder
          - eval_recon
      - studies/recon_diagnostics/params.yaml:
          - overfit_scene
          - overfit_steps
    metrics:
      - studies/recon_diagnostics/results/overfit.json:
          cache: false
    plots:
      - studies/recon_diagnostics/results/overfit.png:
          cache: false
