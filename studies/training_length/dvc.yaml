# Table I against training length (studies/README.md): `dvc repro studies/training_length/dvc.yaml` from the
# repository root. Every stage runs from the repository root (wdir: ../..), reads the main params.yaml and
# data/resized, and changes only train_autoencoder.steps, in memory; the step counts and variants are
# studies/training_length/params.yaml's.
stages:
  train:
    foreach: ${variants}
    do:
      desc: One training of a variant to the longest step count, the model at every shorter count snapshotted on the way
      wdir: ../..
      cmd: >-
        python -m studies.training_length.train ${item} --resized data/resized
        --models studies/training_length/models/${item} --work studies/training_length/checkpoints/${item}
        --metrics studies/training_length/results/train_${item}.json
        --history studies/training_length/results/history_${item}.json
      deps:
        - data/resized
        - studies/__init__.py
        - studies/common.py
        - studies/training_length/__init__.py
        - studies/training_length/train.py
        - studies/training_length/snapshots.py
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
            - train_seed
            - model
            - train_autoencoder
        - studies/training_length/params.yaml:
            - steps
      outs:
        - studies/training_length/models/${item}
        - studies/training_length/checkpoints/${item}:
            persist: true
        - studies/training_length/results/history_${item}.json:
            cache: false
      metrics:
        - studies/training_length/results/train_${item}.json:
            cache: false
  eval_recon:
    desc: Table I's Seen and Full figures of the model at one step count (the main build_maps + eval_recon computation)
    matrix:
      steps: ${steps}
      variant: ${variants}
    wdir: ../..
    cmd: >-
      python -m studies.training_length.eval_recon ${item.steps} ${item.variant} --resized data/resized
      --model studies/training_length/models/${item.variant}/${item.steps}.pt
      --metrics studies/training_length/results/eval_recon_${item.steps}_${item.variant}.json
    deps:
      - data/resized
      - studies/training_length/models/${item.variant}/${item.steps}.pt
      - studies/__init__.py
      - studies/common.py
      - studies/evaluate.py
      - studies/training_length/__init__.py
      - studies/training_length/eval_recon.py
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
      - studies/training_length/results/eval_recon_${item.steps}_${item.variant}.json:
          cache: false
  aggregate:
    desc: Table I per step count, each variant against RNR-Map at the same count; test PSNR and training curves
    wdir: ../..
    cmd: >-
      python -m studies.training_length.aggregate --results studies/training_length/results
      --summary studies/training_length/summary.json --table studies/training_length/recon_steps.md
      --figure studies/training_length/recon_steps.png
    deps:
      - studies/training_length/results
      - studies/__init__.py
      - studies/common.py
      - studies/training_length/__init__.py
      - studies/training_length/aggregate.py
      - studies/training_length/table.py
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
          - train_seed
      - studies/training_length/params.yaml:
          - steps
          - variants
    metrics:
      - studies/training_length/summary.json:
          cache: false
    outs:
      - studies/training_length/recon_steps.md:
          cache: false
    plots:
      - studies/training_length/recon_steps.png:
          cache: false
