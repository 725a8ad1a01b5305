# Sim-to-real study (studies/README.md): `dvc repro studies/sim_to_real/dvc.yaml` from the repository root. Every
# stage runs from the repository root (wdir: ../..), reads the main params.yaml, data/resized and the real scenes of
# data.real (their folders are listed in eval_real's cmd and deps, in data.real's order: the stage refuses others),
# and changes only a design's params, in memory; the designs and variants are studies/sim_to_real/params.yaml's.
stages:
  train:
    desc: One autoencoder of a variant trained with a design's param changes (the main train_autoencoder stage's training)
    matrix:
      design: ${compare}
      variant: ${variants}
    wdir: ../..
    cmd: >-
      python -m studies.sim_to_real.train ${item.design} ${item.variant} --resized data/resized
      --model studies/sim_to_real/models/${item.design}/${item.variant}.pt
      --checkpoint studies/sim_to_real/checkpoints/${item.design}/${item.variant}.ckpt
      --metrics studies/sim_to_real/results/${item.design}/train_${item.variant}.json
    deps:
      - data/resized
      - studies/__init__.py
      - studies/common.py
      - studies/renderer_design/__init__.py
      - studies/renderer_design/design.py
      - studies/renderer_design/train.py
      - studies/training.py
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/config
      - rnr/io
      - rnr/model.py
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/training/__init__.py
      - rnr/training/autoencoder.py
      - rnr/training/checkpoint.py
      - rnr/training/distributed.py
      - rnr/training/photometric.py
      - rnr/training/schedule.py
      - rnr/inference
      - rnr/mapping
      - rnr/rendering
      - studies/sim_to_real/__init__.py
      - studies/sim_to_real/study.py
      - studies/sim_to_real/train.py
    params:
      - params.yaml:
          - train_seed
          - model
          - train_autoencoder
      - studies/sim_to_real/params.yaml:
          - designs.${item.design}
    outs:
      - studies/sim_to_real/models/${item.design}/${item.variant}.pt
      - studies/sim_to_real/checkpoints/${item.design}/${item.variant}.ckpt:
          persist: true
    metrics:
      - studies/sim_to_real/results/${item.design}/train_${item.variant}.json:
          cache: false
  eval_recon:
    desc: Table I's Seen and Full figures of that model on the synthetic test scenes
    matrix:
      design: ${compare}
      variant: ${variants}
    wdir: ../..
    cmd: >-
      python -m studies.sim_to_real.eval_recon ${item.design} ${item.variant} --resized data/resized
      --model studies/sim_to_real/models/${item.design}/${item.variant}.pt
      --metrics studies/sim_to_real/results/${item.design}/eval_recon_${item.variant}.json
    deps:
      - data/resized
      - studies/sim_to_real/models/${item.design}/${item.variant}.pt
      - studies/__init__.py
      - studies/common.py
      - studies/evaluate.py
      - studies/renderer_design/__init__.py
      - studies/renderer_design/design.py
      - studies/renderer_design/eval_recon.py
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/config
      - rnr/io
      - rnr/model.py
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/mapping
      - rnr/rendering
      - studies/sim_to_real/__init__.py
      - studies/sim_to_real/study.py
      - studies/sim_to_real/eval_recon.py
    params:
      - params.yaml:
          - model
          - inference
          - eval_recon
      - studies/sim_to_real/params.yaml:
          - designs.${item.design}
    metrics:
      - studies/sim_to_real/results/${item.design}/eval_recon_${item.variant}.json:
          cache: false
  eval_real:
    desc: Table I of that model on each real scene of data.real (the main eval_real stage's computation), never trained on
    matrix:
      design: ${compare}
      variant: ${variants}
    wdir: ../..
    cmd: >-
      python -m studies.sim_to_real.eval_real ${item.design} ${item.variant}
      --scene-dir ../shared/fixtures/scannet_sun3d_studyroom/export/scene_sun3d_studyroom
      --scene-dir ../shared/fixtures/hololens_office/export/hololens_office
      --model studies/sim_to_real/models/${item.design}/${item.variant}.pt
      --metrics studies/sim_to_real/results/${item.design}/eval_real_${item.variant}.json
    deps:
      - ../shared/fixtures/scannet_sun3d_studyroom/export/scene_sun3d_studyroom
      - ../shared/fixtures/hololens_office/export/hololens_office
      - studies/sim_to_real/models/${item.design}/${item.variant}.pt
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
      - rnr/evaluation/localization.py
      - rnr/evaluation/real_scenes.py
      - rnr/evaluation/recon.py
      - rnr/geometry.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/localization
      - rnr/mapping
      - rnr/model.py
      - rnr/rendering
      - studies/__init__.py
      - studies/common.py
      - studies/renderer_design/__init__.py
      - studies/renderer_design/design.py
      - studies/sim_to_real/__init__.py
      - studies/sim_to_real/study.py
      - studies/sim_to_real/eval_real.py
    params:
      - params.yaml:
          - model
          - inference
          - data.real
          - data.skip_bad_frames
          - resize
          - eval_real
          - eval_recon
      - studies/sim_to_real/params.yaml:
          - designs.${item.design}
    metrics:
      - studies/sim_to_real/results/${item.design}/eval_real_${item.variant}.json:
          cache: false
  aggregate:
    desc: Every design's Table I on the synthetic and the real scenes beside the mean colour, each against the baseline design
    wdir: ../..
    cmd: >-
      python -m studies.sim_to_real.aggregate --results studies/sim_to_real/results
      --summary studies/sim_to_real/summary.json --table studies/sim_to_real/sim_to_real.md
    deps:
      - studies/sim_to_real/results
      - rnr/__init__.py
      - rnr/config
      - rnr/determinism.py
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - studies/__init__.py
      - studies/common.py
      - studies/renderer_design/__init__.py
      - studies/renderer_design/aggregate.py
      - studies/renderer_design/design.py
      - studies/sim_to_real/__init__.py
      - studies/sim_to_real/study.py
      - studies/sim_to_real/aggregate.py
      - rnr/errors.py
      - rnr/io
      - rnr/model.py
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/inference
      - rnr/mapping
      - rnr/rendering
    params:
      - studies/sim_to_real/params.yaml:
          - designs
          - compare
          - variants
          - baseline
    metrics:
      - studies/sim_to_real/summary.json:
          cache: false
    outs:
      - studies/sim_to_real/sim_to_real.md:
          cache: false
