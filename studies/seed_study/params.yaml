# The seed study's own axes (studies/README.md); every other param is the main params.yaml's.
train_seeds: [0, 1, 2]              # train_seed of each training (initial weights, clips, rays); data_seed unchanged
variants: [false_false, true_true]  # RNR-Map and RNR-Map++; false_false is what every other variant is compared with
