# The reconstruction diagnostics' own settings (studies/README.md); every other param is the main params.yaml's.
bands: [1, 4, 8, 16]         # ceiling: height bands of the per-cell colour table
cell_divisions: [1, 2]       # ceiling: cells of model.map.cell_size / division (1: the paper's 0.25 m)
oracle_bands: 8              # oracle latents: 8 bands x (mean RGB, occupancy share) = 32 = model.encoder.latent_dim
renderer_steps: 1500         # oracle latents: steps of the renderer trained on them alone
surface_colour_weights: [0.0, 1.0]  # oracle latents: one renderer per train_autoencoder.surface_colour_weight
overfit_scene: 0             # overfit: the training scene (its index in data/resized/train)
overfit_steps: 400           # overfit: autoencoder steps on that one scene
