# The sim-to-real study's own axes (studies/README.md); every other param is the main params.yaml's.
designs:                             # name -> dotted param changes of the training
  baseline: {}                       # the default profile's training
  photometric:                       # one camera response per clip (train_autoencoder.photometric)
    train_autoencoder.photometric.exposure_stops: 1.0     # x 0.5 ... x 2 exposure
    train_autoencoder.photometric.white_balance: 0.2      # each channel x 0.87 ... x 1.15
    train_autoencoder.photometric.gamma: 0.3              # gamma 0.81 ... 1.23
    train_autoencoder.photometric.blur_sigma_px: 1.0      # input only
    train_autoencoder.photometric.noise_std: 0.02         # input only
    train_autoencoder.photometric.jpeg_quality_min: 50    # input only
compare: [baseline, photometric]     # the designs trained, each for every variant
variants: [true_true]                # RNR-Map++
baseline: baseline                   # the design every other one is measured against
