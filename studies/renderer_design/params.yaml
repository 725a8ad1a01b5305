# The renderer-design study's own axes (studies/README.md); every other param is the main params.yaml's.
designs:                             # name -> dotted param changes
  paper: {model.renderer.composite: rgb, model.renderer.lookup: bilinear}  # the defaults: RGB per sample, GSN's lookup
  feature: {model.renderer.composite: feature}
  normalised: {model.renderer.lookup: normalised}
  feature_normalised: {model.renderer.composite: feature, model.renderer.lookup: normalised}
  paper_seed1: {train_seed: 1, model.renderer.composite: rgb, model.renderer.lookup: bilinear}  # the same two on another
                                     # training seed (a design meets the baseline with its own train_seed)
  feature_normalised_seed1: {train_seed: 1, model.renderer.composite: feature, model.renderer.lookup: normalised}
  nearest: {model.renderer.composite: rgb, model.renderer.lookup: nearest}  # the containing cell's latent (2026-12-24)
  feature_nearest: {model.renderer.composite: feature, model.renderer.lookup: nearest}
  feature_normalised_2400: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                            train_autoencoder.steps: 2400}  # 4x the default steps (constant lr), the best design at 600
  feature_normalised_bands: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                             model.renderer.colour_bands: 8}  # + a linear colour read-out per height band (12-24)
  feature_normalised_bands_cell: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                                  model.renderer.colour_bands: 8, train_autoencoder.colour_retention_level: cell}
  feature_normalised_bands_cell1: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                                   model.renderer.colour_bands: 8, train_autoencoder.colour_retention_level: cell,
                                   train_autoencoder.colour_retention: 1.0}  # colour retention on the map's cells
  feature_normalised_bands_pezero: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                                    model.renderer.colour_bands: 8, model.encoder.pe_init: zero}  # PE stem weights at 0
  feature_normalised_bands_cell1_split16: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                                           model.renderer.colour_bands: 8, train_autoencoder.colour_retention_level: cell,
                                           train_autoencoder.colour_retention: 1.0, model.encoder.pe_free_dim: 16}
                                     # + half of every latent from an RGB-D-only encoder tower (12-24, section 11)
  feature_normalised_bands_cell1_2400: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                                        model.renderer.colour_bands: 8, train_autoencoder.colour_retention_level: cell,
                                        train_autoencoder.colour_retention: 1.0, train_autoencoder.steps: 2400}
                                     # the best 600-step design at 4x the steps (constant lr; section 11)
  feature_normalised_bands_cell1_split16_l2: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                                              model.renderer.colour_bands: 8, train_autoencoder.colour_retention_level: cell,
                                              train_autoencoder.colour_retention: 1.0, model.encoder.pe_free_dim: 16,
                                              train_autoencoder.logit_l2: 0.05}  # + the weight head held off its bound
  feature_normalised_bands_cell1_split16_l2_seed1: {train_seed: 1, model.renderer.composite: feature,
                                                    model.renderer.lookup: normalised, model.renderer.colour_bands: 8,
                                                    train_autoencoder.colour_retention_level: cell,
                                                    train_autoencoder.colour_retention: 1.0,
                                                    model.encoder.pe_free_dim: 16, train_autoencoder.logit_l2: 0.05}
  feature_normalised_bands_cell1_split16_l2_surf1: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                                                    model.renderer.colour_bands: 8,
                                                    train_autoencoder.colour_retention_level: cell,
                                                    train_autoencoder.colour_retention: 1.0,
                                                    model.encoder.pe_free_dim: 16, train_autoencoder.logit_l2: 0.05,
                                                    train_autoencoder.surface_colour_weight: 1.0}
                                     # + the field's colour trained at each ray's sensor surface point (12-24, section 12)
  feature_normalised_bands_cell1_split16_l2_camera: {model.renderer.composite: feature, model.renderer.lookup: normalised,
                                                     model.renderer.colour_bands: 8,
                                                     train_autoencoder.colour_retention_level: cell,
                                                     train_autoencoder.colour_retention: 1.0,
                                                     model.encoder.pe_free_dim: 16, train_autoencoder.logit_l2: 0.05,
                                                     train_autoencoder.photometric.exposure_stops: 1.0,
                                                     train_autoencoder.photometric.white_balance: 0.2,
                                                     train_autoencoder.photometric.gamma: 0.3}
                                     # + one random camera response per clip, input and targets alike: the colour
                                     # prior of one camera stops paying, only the map's colour does (section 12)
  feature_normalised_bands_cell1_split16_l2_surf1_seed1: {train_seed: 1, model.renderer.composite: feature,
                                                          model.renderer.lookup: normalised,
                                                          model.renderer.colour_bands: 8,
                                                          train_autoencoder.colour_retention_level: cell,
                                                          train_autoencoder.colour_retention: 1.0,
                                                          model.encoder.pe_free_dim: 16,
                                                          train_autoencoder.logit_l2: 0.05,
                                                          train_autoencoder.surface_colour_weight: 1.0}
  feature_normalised_bands_cell1_split16_l2_surf1_1200: {model.renderer.composite: feature,
                                                         model.renderer.lookup: normalised,
                                                         model.renderer.colour_bands: 8,
                                                         train_autoencoder.colour_retention_level: cell,
                                                         train_autoencoder.colour_retention: 1.0,
                                                         model.encoder.pe_free_dim: 16, train_autoencoder.logit_l2: 0.05,
                                                         train_autoencoder.surface_colour_weight: 1.0,
                                                         train_autoencoder.steps: 1200}  # 2x the steps (constant lr)
  feature_normalised_bands_cell1_split16_l2_surf5: {model.renderer.composite: feature,
                                                   model.renderer.lookup: normalised,
                                                   model.renderer.colour_bands: 8,
                                                   train_autoencoder.colour_retention_level: cell,
                                                   train_autoencoder.colour_retention: 1.0,
                                                   model.encoder.pe_free_dim: 16, train_autoencoder.logit_l2: 0.05,
                                                   train_autoencoder.surface_colour_weight: 5.0}
  feature_normalised_bands_cell1_split16_l2_surf20: {model.renderer.composite: feature,
                                                    model.renderer.lookup: normalised,
                                                    model.renderer.colour_bands: 8,
                                                    train_autoencoder.colour_retention_level: cell,
                                                    train_autoencoder.colour_retention: 1.0,
                                                    model.encoder.pe_free_dim: 16, train_autoencoder.logit_l2: 0.05,
                                                    train_autoencoder.surface_colour_weight: 20.0}
  feature_normalised_bands_cell1_split16_l2_surf20_seed1: {train_seed: 1, model.renderer.composite: feature,
                                                          model.renderer.lookup: normalised,
                                                          model.renderer.colour_bands: 8,
                                                          train_autoencoder.colour_retention_level: cell,
                                                          train_autoencoder.colour_retention: 1.0,
                                                          model.encoder.pe_free_dim: 16,
                                                          train_autoencoder.logit_l2: 0.05,
                                                          train_autoencoder.surface_colour_weight: 20.0}
  feature_normalised_bands_cell1_split16_l2_surf20_free1: {model.renderer.composite: feature,
                                                          model.renderer.lookup: normalised,
                                                          model.renderer.colour_bands: 8,
                                                          train_autoencoder.colour_retention_level: cell,
                                                          train_autoencoder.colour_retention: 1.0,
                                                          model.encoder.pe_free_dim: 16,
                                                          train_autoencoder.logit_l2: 0.05,
                                                          train_autoencoder.surface_colour_weight: 20.0,
                                                          train_autoencoder.free_space_weight: 1.0}  # + the free-space term (section 13)
compare: [paper, feature_normalised, paper_seed1, feature_normalised_seed1, nearest, feature_nearest,
          feature_normalised_2400, feature_normalised_bands, feature_normalised_bands_cell,
          feature_normalised_bands_cell1, feature_normalised_bands_pezero,
          feature_normalised_bands_cell1_split16, feature_normalised_bands_cell1_2400,
          feature_normalised_bands_cell1_split16_l2, feature_normalised_bands_cell1_split16_l2_seed1,
          feature_normalised_bands_cell1_split16_l2_surf1, feature_normalised_bands_cell1_split16_l2_camera,
          feature_normalised_bands_cell1_split16_l2_surf1_seed1, feature_normalised_bands_cell1_split16_l2_surf1_1200,
          feature_normalised_bands_cell1_split16_l2_surf5, feature_normalised_bands_cell1_split16_l2_surf20,
          feature_normalised_bands_cell1_split16_l2_surf20_seed1,
          feature_normalised_bands_cell1_split16_l2_surf20_free1]
          # the designs trained, each for every variant
variants: [false_false, true_true]   # RNR-Map and RNR-Map++
baseline: paper                      # the design of compare every other one is measured against, variant by variant
map_colour:                          # stage map_colour: linear colour read-outs of these designs' map latents
  designs: [nearest, feature_nearest, feature_normalised_2400, feature_normalised_bands,
            feature_normalised_bands_cell, feature_normalised_bands_cell1, feature_normalised_bands_pezero,
            feature_normalised_bands_cell1_split16, feature_normalised_bands_cell1_2400,
            feature_normalised_bands_cell1_split16_l2, feature_normalised_bands_cell1_split16_l2_seed1,
            feature_normalised_bands_cell1_split16_l2_surf1, feature_normalised_bands_cell1_split16_l2_camera,
            feature_normalised_bands_cell1_split16_l2_surf1_seed1, feature_normalised_bands_cell1_split16_l2_surf1_1200,
            feature_normalised_bands_cell1_split16_l2_surf5, feature_normalised_bands_cell1_split16_l2_surf20,
            feature_normalised_bands_cell1_split16_l2_surf20_seed1,
            feature_normalised_bands_cell1_split16_l2_surf20_free1]
  train_scenes: 6                    # the first this many training scenes fit the read-outs
  stride: 10                         # every stride-th frame of each scene (Table I's Full stride)
render_samples:                      # stage render_samples: pictures of these designs' RNR-Map++ renders
  designs: [feature_normalised_bands_cell1, feature_normalised_bands_cell1_2400, feature_normalised_bands_cell1_split16,
            feature_normalised_bands_cell1_split16_l2, feature_normalised_bands_cell1_split16_l2_surf1,
            feature_normalised_bands_cell1_split16_l2_camera, feature_normalised_bands_cell1_split16_l2_surf1_seed1,
            feature_normalised_bands_cell1_split16_l2_surf1_1200, feature_normalised_bands_cell1_split16_l2_surf5,
            feature_normalised_bands_cell1_split16_l2_surf20, feature_normalised_bands_cell1_split16_l2_surf20_seed1,
            feature_normalised_bands_cell1_split16_l2_surf20_free1]
  scene: synth_test_005              # a test scene (data/resized/test)
  frames: [20, 80, 140]
surface_render:                      # stage surface_render: the render against its field at the true point and at the rendered depth
  designs: [feature_normalised_bands_cell1_split16_l2_surf1, feature_normalised_bands_cell1_split16_l2_surf5,
            feature_normalised_bands_cell1_split16_l2_surf20, feature_normalised_bands_cell1_split16_l2_surf20_seed1,
            feature_normalised_bands_cell1_split16_l2_surf20_free1]
  scenes: 3                          # the first this many test scenes (the colour-shift probe's)
  stride: 20                         # every stride-th frame of each
