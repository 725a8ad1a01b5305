# The paper's setting: ScanNet, 500 training scenes drawn with the seed from the official train
# list and the 100 official test scenes. Point `root` at a ScanNet copy (`scans/` with
# <scene>/<scene>.sens or exported <scene>/{color,depth,pose,intrinsic} folders), e.g. by
#   ln -s /datasets/scannet/scans data/scannet
# then: python -m rnr.config apply configs/paper.yaml && dvc repro   (a GPU machine is advised).
data:
  train:
    source: scannet
    root: data/scannet
    scenes: 500
    split_list: train
    up: z
  test:
    source: scannet
    root: data/scannet
    scenes: 100
    split_list: test
    up: z
resize:
  workers: 8
model:
  renderer:
    layers: 8
    width: 128
    pe_bands: 10
    samples: 64
    far: 8.0
