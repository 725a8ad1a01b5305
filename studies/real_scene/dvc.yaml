# Table I and Table II's methods on the real RGB-D fixture scene (studies/README.md), with the main pipeline's trained
# models: `dvc repro studies/real_scene/dvc.yaml` from the repository root. The fixture lives outside the repository
# (studies/real_scene/params.yaml: fixture.root, beside the clone); DVC tracks it as an external dependency.
stages:
  recon:
    desc: Table I on the real scene - every autoencoder's renders of the Seen, Unseen and Full frames from the scene's map
    wdir: ../..
    cmd: >-
      python -m studies.real_scene.recon --fixture ${fixture.root}/${fixture.scene} --models models/autoencoder
      --synthetic reports/recon.json --metrics studies/real_scene/recon.json
      --table studies/real_scene/recon_fixture.md --figure studies/real_scene/recon_fixture.png
    deps:
      - ${fixture.root}/${fixture.scene}
      - models/autoencoder/false_false.pt
      - models/autoencoder/true_false.pt
      - models/autoencoder/false_true.pt
      - models/autoencoder/true_true.pt
      - reports/recon.json
      - studies/__init__.py
      - studies/common.py
      - studies/real_scene/__init__.py
      - studies/real_scene/recon.py
      - studies/real_scene/scene.py
      - studies/real_scene/fixture_recon.py
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/config
      - rnr/io
      - rnr/model.py
      - rnr/data
      - rnr/evaluation/__init__.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/mapping
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/recon_table.py
      - rnr/reporting/figures.py
    params:
      - params.yaml:
          - model
          - resize
          - eval_recon
    metrics:
      - studies/real_scene/recon.json:
          cache: false
    outs:
      - studies/real_scene/recon_fixture.md:
          cache: false
    plots:
      - studies/real_scene/recon_fixture.png:
          cache: false
  localization:
    desc: Table II's RNR-Map and RNR-Map++ (with and without the particle filter) on the real scene, one sequence
    wdir: ../..
    cmd: >-
      python -m studies.real_scene.localization --fixture ${fixture.root}/${fixture.scene}
      --autoencoders models/autoencoder --localizers models/localizer --metrics studies/real_scene/localization.json
    deps:
      - ${fixture.root}/${fixture.scene}
      - models/autoencoder/false_false.pt
      - models/autoencoder/true_false.pt
      - models/autoencoder/false_true.pt
      - models/autoencoder/true_true.pt
      - models/localizer/rnr_map.pt
      - models/localizer/proposed.pt
      - studies/__init__.py
      - studies/common.py
      - studies/real_scene/__init__.py
      - studies/real_scene/localization.py
      - studies/real_scene/scene.py
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/config
      - rnr/io
      - rnr/model.py
      - rnr/data
      - rnr/evaluation/__init__.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/mapping
      - rnr/rendering
      - rnr/evaluation/localization.py
      - rnr/localization
    params:
      - params.yaml:
          - data_seed
          - weight
          - pe
          - model
          - resize
          - localizer
          - particle_filter
          - eval_localization
    metrics:
      - studies/real_scene/localization.json:
          cache: false
