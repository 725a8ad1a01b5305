# Table I over training seeds (studies/README.md): `dvc repro studies/seed_study/dvc.yaml` from the repository root.
# Every stage runs from the repository root (wdir: ../..), reads the main params.yaml and data/resized, and changes
# only train_seed, in memory; the seeds and variants are studies/seed_study/params.yaml's.
stages:
  train:
    desc: One autoencoder of a variant trained with train_seed=<seed> (the main train_autoencoder stage's training)
    matrix:
      seed: ${train_seeds}
      variant: ${variants}
    wdir: ../..
    cmd: >-
      python -m studies.seed_study.train ${item.seed} ${item.variant} --resized data/resized
      --model studies/seed_study/models/seed${item.seed}/${item.variant}.pt
      --checkpoint studies/seed_study/checkpoints/seed${item.seed}/${item.variant}.ckpt
      --metrics studies/seed_study/results/seed${item.seed}/train_${item.variant}.json
    deps:
      - data/resized
      - studies/__init__.py
      - studies/common.py
      - studies/seed_study/__init__.py
      - studies/seed_study/train.py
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
    params:
      - params.yaml:
          - model
          - train_autoencoder
    outs:
      - studies/seed_study/models/seed${item.seed}/${item.variant}.pt
      - studies/seed_study/checkpoints/seed${item.seed}/${item.variant}.ckpt:
          persist: true
    metrics:
      - studies/seed_study/results/seed${item.seed}/train_${item.variant}.json:
          cache: false
  eval_recon:
    desc: Table I's Seen and Full figures of that model (the main build_maps + eval_recon computation)
    matrix:
      seed: ${train_seeds}
      variant: ${variants}
    wdir: ../..
    cmd: >-
      python -m studies.seed_study.eval_recon ${item.seed} ${item.variant} --resized data/resized
      --model studies/seed_study/models/seed${item.seed}/${item.variant}.pt
      --metrics studies/seed_study/results/seed${item.seed}/eval_recon_${item.variant}.json
    deps:
      - data/resized
      - studies/seed_study/models/seed${item.seed}/${item.variant}.pt
      - studies/__init__.py
      - studies/common.py
      - studies/evaluate.py
      - studies/seed_study/__init__.py
      - studies/seed_study/eval_recon.py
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
    params:
      - params.yaml:
          - model
          - inference
          - eval_recon
    metrics:
      - studies/seed_study/results/seed${item.seed}/eval_recon_${item.variant}.json:
          cache: false
  aggregate:
    desc: Each variant's figures over the seeds; Full and Seen PSNR minus RNR-Map's, seed by seed, with a 95 % t interval
    wdir: ../..
    cmd: >-
      python -m studies.seed_study.aggregate --results studies/seed_study/results
      --summary studies/seed_study/summary.json --table studies/seed_study/recon_seeds.md
    deps:
      - studies/seed_study/results
      - studies/__init__.py
      - studies/common.py
      - studies/seed_study/__init__.py
      - studies/seed_study/aggregate.py
      - studies/seed_study/stats.py
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/config
      - rnr/io
      - rnr/model.py
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/inference
      - rnr/mapping
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/recon_table.py
      - rnr/reporting/figures.py
    params:
      - params.yaml:
          - train_autoencoder.steps
      - studies/seed_study/params.yaml:
          - train_seeds
          - variants
    metrics:
      - studies/seed_study/summary.json:
          cache: false
    outs:
      - studies/seed_study/recon_seeds.md:
          cache: false
