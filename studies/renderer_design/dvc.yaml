# Table I per renderer design (studies/README.md): `dvc repro studies/renderer_design/dvc.yaml` from the repository
# root. Every stage runs from the repository root (wdir: ../..), reads the main params.yaml and data/resized, and
# changes only a design's params, in memory; the designs and variants are studies/renderer_design/params.yaml's.
stages:
  train:
    desc: One autoencoder of a variant trained with a design's param changes (the main train_autoencoder stage's training)
    matrix:
      design: ${compare}
      variant: ${variants}
    wdir: ../..
    cmd: >-
      python -m studies.renderer_design.train ${item.design} ${item.variant} --resized data/resized
      --model studies/renderer_design/models/${item.design}/${item.variant}.pt
      --checkpoint studies/renderer_design/checkpoints/${item.design}/${item.variant}.ckpt
      --metrics studies/renderer_design/results/${item.design}/train_${item.variant}.json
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
    params:
      - params.yaml:
          - train_seed
          - model
          - train_autoencoder
      - studies/renderer_design/params.yaml:
          - designs.${item.design}
    outs:
      - studies/renderer_design/models/${item.design}/${item.variant}.pt
      - studies/renderer_design/checkpoints/${item.design}/${item.variant}.ckpt:
          persist: true
    metrics:
      - studies/renderer_design/results/${item.design}/train_${item.variant}.json:
          cache: false
  eval_recon:
    desc: Table I's Seen and Full figures of that model (the main build_maps + eval_recon computation)
    matrix:
      design: ${compare}
      variant: ${variants}
    wdir: ../..
    cmd: >-
      python -m studies.renderer_design.eval_recon ${item.design} ${item.variant} --resized data/resized
      --model studies/renderer_design/models/${item.design}/${item.variant}.pt
      --metrics studies/renderer_design/results/${item.design}/eval_recon_${item.variant}.json
    deps:
      - data/resized
      - studies/renderer_design/models/${item.design}/${item.variant}.pt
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
    params:
      - params.yaml:
          - model
          - inference
          - eval_recon
      - studies/renderer_design/params.yaml:
          - designs.${item.design}
    metrics:
      - studies/renderer_design/results/${item.design}/eval_recon_${item.variant}.json:
          cache: false
  map_colour:
    desc: How much colour the model's map latents hold at the true surface, read out linearly, beside its field there
      (docs/studies/recon-diagnostics.md section 10)
    matrix:
      design: ${map_colour.designs}
      variant: ${variants}
    wdir: ../..
    cmd: >-
      python -m studies.renderer_design.map_colour ${item.design} ${item.variant} --resized data/resized
      --model studies/renderer_design/models/${item.design}/${item.variant}.pt
      --metrics studies/renderer_design/results/${item.design}/map_colour_${item.variant}.json
    deps:
      - data/resized
      - studies/renderer_design/models/${item.design}/${item.variant}.pt
      - studies/__init__.py
      - studies/common.py
      - studies/recon_diagnostics/__init__.py
      - studies/recon_diagnostics/band_colours.py
      - studies/renderer_design/__init__.py
      - studies/renderer_design/design.py
      - studies/renderer_design/map_colour.py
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
      - studies/renderer_design/params.yaml:
          - designs.${item.design}
          - map_colour.train_scenes
          - map_colour.stride
    metrics:
      - studies/renderer_design/results/${item.design}/map_colour_${item.variant}.json:
          cache: false
  map_colour_table:
    desc: Every map_colour probe in one table (map_colour.md), in dB over the frames' mean colour
    wdir: ../..
    cmd: >-
      python -m studies.renderer_design.map_colour_table --results studies/renderer_design/results
      --table studies/renderer_design/map_colour.md
    deps:
      - studies/renderer_design/results
      - studies/__init__.py
      - studies/common.py
      - studies/recon_diagnostics/__init__.py
      - studies/recon_diagnostics/band_colours.py
      - studies/renderer_design/__init__.py
      - studies/renderer_design/design.py
      - studies/renderer_design/map_colour.py
      - studies/renderer_design/map_colour_table.py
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
      - studies/renderer_design/params.yaml:
          - map_colour
          - variants
    outs:
      - studies/renderer_design/map_colour.md:
          cache: false
  render_samples:
    desc: Pictures of one design's RNR-Map++ renders (truth, mean colour, render, sensor and rendered depth)
    matrix:
      design: ${render_samples.designs}
    wdir: ../..
    cmd: >-
      python -m studies.renderer_design.render_samples ${item.design} --resized data/resized
      --model studies/renderer_design/models/${item.design}/true_true.pt
      --figure studies/renderer_design/figures/${item.design}.png
    deps:
      - data/resized
      - studies/renderer_design/models/${item.design}/true_true.pt
      - studies/__init__.py
      - studies/common.py
      - studies/renderer_design/__init__.py
      - studies/renderer_design/design.py
      - studies/renderer_design/render_samples.py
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
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
    params:
      - params.yaml:
          - model
          - inference
      - studies/renderer_design/params.yaml:
          - designs.${item.design}
          - render_samples.scene
          - render_samples.frames
    outs:
      - studies/renderer_design/figures/${item.design}.png:
          cache: false
  surface_render:
    desc: One design's RNR-Map++ render against its field's colour at the true surface point and at the rendered depth
      (docs/studies/recon-diagnostics.md section 13)
    matrix:
      design: ${surface_render.designs}
    wdir: ../..
    cmd: >-
      python -m studies.renderer_design.surface_render ${item.design} --resized data/resized
      --model studies/renderer_design/models/${item.design}/true_true.pt
      --metrics studies/renderer_design/results/${item.design}/surface_render.json
      --figure studies/renderer_design/figures/surface_render_${item.design}.png
    deps:
      - data/resized
      - studies/renderer_design/models/${item.design}/true_true.pt
      - studies/__init__.py
      - studies/common.py
      - studies/renderer_design/__init__.py
      - studies/renderer_design/design.py
      - studies/renderer_design/render_samples.py
      - studies/renderer_design/surface_render.py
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
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
    params:
      - params.yaml:
          - model
          - inference
      - studies/renderer_design/params.yaml:
          - designs.${item.design}
          - surface_render
          - render_samples.scene
          - render_samples.frames
    metrics:
      - studies/renderer_design/results/${item.design}/surface_render.json:
          cache: false
    outs:
      - studies/renderer_design/figures/surface_render_${item.design}.png:
          cache: false
  aggregate:
    desc: Every design's Table I figures beside the mean colour; each design minus the baseline design, variant by variant
    wdir: ../..
    cmd: >-
      python -m studies.renderer_design.aggregate --results studies/renderer_design/results
      --summary studies/renderer_design/summary.json --table studies/renderer_design/recon_designs.md
    deps:
      - studies/renderer_design/results
      - studies/__init__.py
      - studies/common.py
      - studies/renderer_design/__init__.py
      - studies/renderer_design/aggregate.py
      - studies/renderer_design/design.py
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
    params:
      - params.yaml:
          - train_autoencoder.steps
      - studies/renderer_design/params.yaml:
          - designs
          - compare
          - variants
          - baseline
    metrics:
      - studies/renderer_design/summary.json:
          cache: false
    outs:
      - studies/renderer_design/recon_designs.md:
          cache: false
