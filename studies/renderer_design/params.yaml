# The renderer-design study's own axes (studies/README.md); every other param is the main params.yaml's.
designs:                             # name -> dotted param changes
  paper: {}                          # the defaults: RGB per sample, GSN's zero-padded bilinear lookup
  feature: {model.renderer.composite: feature}
  normalised: {model.renderer.lookup: normalised}
  feature_normalised: {model.renderer.composite: feature, model.renderer.lookup: normalised}
compare: [paper, feature_normalised] # the designs trained (each for every variant) and compared
variants: [false_false, true_true]   # RNR-Map and RNR-Map++
baseline: paper                      # the design of compare every other one is measured against, variant by variant
