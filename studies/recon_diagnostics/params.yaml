# The reconstruction diagnostics' own settings (studies/README.md); every other param is the main params.yaml's.
bands: [1, 4, 8, 16]         # ceiling: height bands of the per-cell colour table
cell_divisions: [1, 2]       # ceiling: cells of model.map.cell_size / division (1: the paper's 0.25 m)
oracle_bands: 8              # oracle latents: 8 bands x (mean RGB, occupancy share) = 32 = model.encoder.latent_dim
renderer_steps: 1500         # oracle latents: steps of the renderer trained on them alone
renderer_variants:           # oracle latents: one renderer per entry, each a mapping of dotted param changes
  paper: {}                                                  # the defaults: RGB per sample, GSN's bilinear lookup
  feature_normalised: {model.renderer.composite: feature, model.renderer.lookup: normalised}  # features composited and
                                                             # decoded afterwards (original RNR-Map), latents over observed cells
overfit_scene: 0             # overfit: the training scene (its index in data/resized/train)
overfit_steps: 400           # overfit: autoencoder steps on that one scene
