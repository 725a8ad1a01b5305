# The training-length study's own axes (studies/README.md); every other param is the main params.yaml's.
steps: [600, 1200, 2400]            # train_autoencoder.steps of each evaluated model; the longest is trained, the rest snapshotted
variants: [false_false, true_true]  # RNR-Map and RNR-Map++; false_false is what every other variant is compared with
