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
