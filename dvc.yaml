# The pipeline (see README.md and ../shared/DESIGN.md). Stage scripts are thin: stages/<name>.py
# reads params.yaml strictly and calls one rnr function. Params are tracked by value, code by file.
stages:
  check_params:
    desc: Validate params.yaml (unknown keys, types, ranges) before any stage runs or DVC removes an output
    cmd: python -m stages.check_params --params params.yaml --out reports/stages/check_params.json
    deps:
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/config
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - stages/__init__.py
      - stages/_common.py
      - stages/check_params.py
    params:
      - params.yaml:
    outs:
      - reports/stages/check_params.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
  prepare_data:
    desc: Generate the embedded synthetic scenes or select the ScanNet subset; manifest of kept/dropped frames
    cmd: >-
      python -m stages.prepare_data --out data/prepared --metrics reports/stages/prepare_data.json
    deps:
      - reports/stages/check_params.json
      - rnr/data/splits
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/prepare.py
      - rnr/data/raycast.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/synthetic.py
      - rnr/data/synthetic_geometry.py
      - rnr/data/textures.py
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - stages/__init__.py
      - stages/_common.py
      - stages/prepare_data.py
    params:
      - data_seed
      - data
      - synthetic
    outs:
      - data/prepared
      - reports/stages/prepare_data.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
  resize:
    desc: Every kept frame at fx = fy = 128, colour registered to depth, z-up world with the floor at z = 0
    cmd: >-
      python -m stages.resize --manifest data/prepared/manifest.json --out data/resized
      --metrics reports/stages/resize.json
    deps:
      - reports/stages/check_params.json
      - data/prepared
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/gravity.py
      - rnr/data/resize.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/store.py
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - stages/__init__.py
      - stages/_common.py
      - stages/resize.py
    params:
      - resize
    outs:
      - data/resized
      - reports/stages/resize.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
  train_autoencoder:
    desc: Train encoder + renderer of one Weight x PE variant as an autoencoder (resumes from its checkpoint)
    matrix:
      weight: [true, false]
      pe: [true, false]
    cmd: >-
      python -m stages.train_autoencoder ${item.weight} ${item.pe} --resized data/resized --released released/autoencoder
      --model models/autoencoder/${item.weight}_${item.pe}.pt --checkpoint checkpoints/autoencoder/${item.weight}_${item.pe}.ckpt
      --metrics reports/stages/train_autoencoder_${item.weight}_${item.pe}.json --figure reports/figures/loss_${item.weight}_${item.pe}.png
    deps:
      - reports/stages/check_params.json
      - data/resized
      - released/autoencoder
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/model.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/mapping
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - rnr/training/__init__.py
      - rnr/training/autoencoder.py
      - rnr/training/checkpoint.py
      - rnr/training/distributed.py
      - rnr/training/photometric.py
      - rnr/training/released.py
      - rnr/training/schedule.py
      - stages/__init__.py
      - stages/_common.py
      - stages/train_autoencoder.py
    params:
      - train_seed
      - model
      - train_autoencoder
    outs:
      - models/autoencoder/${item.weight}_${item.pe}.pt
      - checkpoints/autoencoder/${item.weight}_${item.pe}.ckpt:
          persist: true
      - reports/stages/train_autoencoder_${item.weight}_${item.pe}.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
    plots:
      - reports/figures/loss_${item.weight}_${item.pe}.png:
          cache: false
  build_maps:
    desc: Global maps of the test scenes from their uniformly sampled 10 % frames; F_reg time per frame
    matrix:
      weight: [true, false]
      pe: [true, false]
    cmd: >-
      python -m stages.build_maps ${item.weight} ${item.pe} --resized data/resized
      --model models/autoencoder/${item.weight}_${item.pe}.pt --out data/maps/${item.weight}_${item.pe} --metrics reports/stages/build_maps_${item.weight}_${item.pe}.json
    deps:
      - reports/stages/check_params.json
      - data/resized
      - models/autoencoder/${item.weight}_${item.pe}.pt
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/model.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/mapping/__init__.py
      - rnr/mapping/encoder.py
      - rnr/mapping/fusion.py
      - rnr/mapping/height_share.py
      - rnr/mapping/positional.py
      - rnr/mapping/registration.py
      - rnr/mapping/weights.py
      - rnr/rendering
      - stages/__init__.py
      - stages/_common.py
      - stages/build_maps.py
    params:
      - model
      - inference
    outs:
      - data/maps/${item.weight}_${item.pe}
      - reports/stages/build_maps_${item.weight}_${item.pe}.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
  eval_recon:
    desc: Render the Seen and Full test frames from the maps; PSNR, SSIM (scikit-image), LPIPS when available
    matrix:
      weight: [true, false]
      pe: [true, false]
    cmd: >-
      python -m stages.eval_recon ${item.weight} ${item.pe} --resized data/resized
      --model models/autoencoder/${item.weight}_${item.pe}.pt --maps data/maps/${item.weight}_${item.pe} --metrics reports/stages/eval_recon_${item.weight}_${item.pe}.json
      --samples data/recon_samples/${item.weight}_${item.pe}.npz
    deps:
      - reports/stages/check_params.json
      - data/resized
      - data/maps/${item.weight}_${item.pe}
      - models/autoencoder/${item.weight}_${item.pe}.pt
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/model.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/mapping/__init__.py
      - rnr/mapping/encoder.py
      - rnr/mapping/fusion.py
      - rnr/mapping/height_share.py
      - rnr/mapping/positional.py
      - rnr/mapping/registration.py
      - rnr/mapping/weights.py
      - rnr/rendering
      - stages/__init__.py
      - stages/_common.py
      - stages/eval_recon.py
    params:
      - model
      - eval_recon
    outs:
      - data/recon_samples/${item.weight}_${item.pe}.npz
      - reports/stages/eval_recon_${item.weight}_${item.pe}.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
  recon_report:
    desc: Table I (reports/tables/recon.md, .tex), recon metrics, reconstruction and weight-map figures
    cmd: >-
      python -m stages.recon_report --stage-reports reports/stages --samples data/recon_samples
      --model models/autoencoder/true_true.pt --resized data/resized --tables reports/tables
      --figures reports/figures --metrics reports/recon.json
    deps:
      - reports/stages/check_params.json
      - reports/stages/eval_recon_true_true.json
      - reports/stages/eval_recon_true_false.json
      - reports/stages/eval_recon_false_true.json
      - reports/stages/eval_recon_false_false.json
      - reports/stages/build_maps_true_true.json
      - reports/stages/build_maps_true_false.json
      - reports/stages/build_maps_false_true.json
      - reports/stages/build_maps_false_false.json
      - data/recon_samples/true_true.npz
      - data/recon_samples/false_false.npz
      - models/autoencoder/true_true.pt
      - data/resized
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/model.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/mapping/__init__.py
      - rnr/mapping/encoder.py
      - rnr/mapping/fusion.py
      - rnr/mapping/height_share.py
      - rnr/mapping/positional.py
      - rnr/mapping/registration.py
      - rnr/mapping/weights.py
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - rnr/reporting/recon_table.py
      - stages/__init__.py
      - stages/_common.py
      - stages/recon_report.py
    params:
      - model
    outs:
      - reports/tables/recon.md:
          cache: false
      - reports/tables/recon.tex:
          cache: false
      - reports/recon.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
    plots:
      - reports/figures/recon_samples.png:
          cache: false
      - reports/figures/weight_maps.png:
          cache: false
  train_localizer:
    foreach:  # each method depends on its own autoencoder only, so `-S weight=false` leaves rnr_map cached
      rnr_map:
        autoencoder: false_false
      proposed:
        autoencoder: ${weight}_${pe}
    do:
      desc: Correlation localizer (F_k, F_q, F_E) on a frozen encoder; rnr_map = false_false + plain rotation, proposed = weight/pe + weighted rotation (eq. 8)
      cmd: >-
        python -m stages.train_localizer ${key} --resized data/resized
        --autoencoder models/autoencoder/${item.autoencoder}.pt --model models/localizer/${key}.pt
        --checkpoint checkpoints/localizer/${key}.ckpt --metrics reports/stages/train_localizer_${key}.json
        --figure reports/figures/loss_localizer_${key}.png
      deps:
        - reports/stages/check_params.json
        - data/resized
        - models/autoencoder/${item.autoencoder}.pt
        - rnr/__init__.py
        - rnr/determinism.py
        - rnr/device.py
        - rnr/errors.py
        - rnr/model.py
        - rnr/config
        - rnr/data/__init__.py
        - rnr/data/store.py
        - rnr/inference
        - rnr/io/__init__.py
        - rnr/io/atomic.py
        - rnr/io/tensor_files.py
        - rnr/localization/__init__.py
        - rnr/localization/correlation.py
        - rnr/localization/heatmap.py
        - rnr/localization/net.py
        - rnr/localization/pose.py
        - rnr/localization/query.py
        - rnr/localization/rotation.py
        - rnr/localization/unet.py
        - rnr/mapping/__init__.py
        - rnr/mapping/encoder.py
        - rnr/mapping/fusion.py
        - rnr/mapping/height_share.py
        - rnr/mapping/positional.py
        - rnr/mapping/registration.py
        - rnr/mapping/weights.py
        - rnr/rendering
        - rnr/reporting/__init__.py
        - rnr/reporting/figures.py
        - rnr/reporting/training_figures.py
        - rnr/training/__init__.py
        - rnr/training/checkpoint.py
        - rnr/training/distributed.py
        - rnr/training/localizer.py
        - rnr/training/schedule.py
        - stages/__init__.py
        - stages/_common.py
        - stages/train_localizer.py
      params: [train_seed, model, localizer, train_localizer]  # weight and pe: in the proposed method's autoencoder path
      outs:
        - models/localizer/${key}.pt
        - checkpoints/localizer/${key}.ckpt:
            persist: true
        - reports/stages/train_localizer_${key}.json:
            cache: false
            persist: true  # a failed re-run keeps the last good one (atomic overwrite)
      plots:
        - reports/figures/loss_localizer_${key}.png:
            cache: false
  eval_localization:
    desc: Table II on the test scenes - RNR-Map and RNR-Map++ with and without the particle filter, Loc-NeRF; kidnapping; times side by side
    cmd: >-
      python -m stages.eval_localization --resized data/resized --maps data/maps --autoencoders models/autoencoder
      --localizers models/localizer --out reports/localization.json --tracks data/localization/tracks.npz
      --figures reports/figures
    deps:
      - reports/stages/check_params.json
      - data/resized
      - data/maps/false_false
      - data/maps/${weight}_${pe}
      - models/autoencoder/false_false.pt
      - models/autoencoder/${weight}_${pe}.pt
      - models/localizer/rnr_map.pt
      - models/localizer/proposed.pt
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/model.py
      - rnr/baselines/__init__.py
      - rnr/baselines/loc_nerf.py
      - rnr/baselines/optim_tracking.py
      - rnr/baselines/rays.py
      - rnr/baselines/render_map.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/store.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/common_frames.py
      - rnr/evaluation/error_breakdown.py
      - rnr/evaluation/localization.py
      - rnr/evaluation/localization_suite.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/localization
      - rnr/mapping/__init__.py
      - rnr/mapping/encoder.py
      - rnr/mapping/fusion.py
      - rnr/mapping/height_share.py
      - rnr/mapping/positional.py
      - rnr/mapping/registration.py
      - rnr/mapping/weights.py
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - rnr/reporting/localization_figures.py
      - stages/__init__.py
      - stages/_common.py
      - stages/eval_localization.py
    params: [data_seed, weight, pe, model, localizer, eval_localization, particle_filter, loc_nerf, optim, inference]
    outs:
      - data/localization
      - reports/localization.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
    plots:
      - reports/figures/loc_error_cdf.png:
          cache: false
      - reports/figures/loc_trajectories.png:
          cache: false
      - reports/figures/loc_heatmaps.png:
          cache: false
  eval_real:
    foreach: ${data.real}  # one stage per real scene: eval_real@0, eval_real@1, ... (data.real's order)
    do:
      desc: Tables I and II on a real RGB-D scene (never trained on) - the four variants' renders with the oracle and depth, RNR-Map / RNR-Map++ with and without the particle filter, the map_centre baseline
      cmd: >-
        python -m stages.eval_real ${item.scene} --scene-dir ${item.root}/${item.scene}
        --manifest data/prepared/manifest.json --autoencoders models/autoencoder --localizers models/localizer
        --out reports/real/${item.scene}.json --recon-figure reports/figures/real_${item.scene}.png
        --track-figure reports/figures/real_${item.scene}_tracks.png
      deps:
        - reports/stages/check_params.json
        - ${item.root}/${item.scene}
        - data/prepared/manifest.json
        - models/autoencoder/false_false.pt
        - models/autoencoder/true_false.pt
        - models/autoencoder/false_true.pt
        - models/autoencoder/true_true.pt
        - models/localizer/rnr_map.pt
        - models/localizer/proposed.pt
        - rnr/__init__.py
        - rnr/determinism.py
        - rnr/errors.py
        - rnr/geometry.py
        - rnr/model.py
        - rnr/config
        - rnr/data/__init__.py
        - rnr/data/gravity.py
        - rnr/data/prepare.py
        - rnr/data/raycast.py
        - rnr/data/real.py
        - rnr/data/resize.py
        - rnr/data/scannet.py
        - rnr/data/scannet_layout.py
        - rnr/data/store.py
        - rnr/data/synthetic.py
        - rnr/data/synthetic_geometry.py
        - rnr/data/textures.py
        - rnr/evaluation/__init__.py
        - rnr/evaluation/localization.py
        - rnr/evaluation/real_scenes.py
        - rnr/evaluation/recon.py
        - rnr/inference
        - rnr/io/__init__.py
        - rnr/io/atomic.py
        - rnr/io/tensor_files.py
        - rnr/localization
        - rnr/mapping/__init__.py
        - rnr/mapping/encoder.py
        - rnr/mapping/fusion.py
        - rnr/mapping/height_share.py
        - rnr/mapping/positional.py
        - rnr/mapping/registration.py
        - rnr/mapping/weights.py
        - rnr/rendering
        - rnr/reporting/__init__.py
        - rnr/reporting/figures.py
        - rnr/reporting/inputs.py
        - rnr/reporting/localization_common.py
        - rnr/reporting/localization_figures.py
        - rnr/reporting/localization_table.py
        - rnr/reporting/real_table.py
        - rnr/reporting/recon_table.py
        - stages/__init__.py
        - stages/_common.py
        - stages/eval_real.py
      params: [data_seed, weight, pe, data.real, data.skip_bad_frames, resize, model, eval_recon, eval_real, localizer, eval_localization, particle_filter, inference]
      outs:
        - reports/real/${item.scene}.json:
            cache: false
            persist: true  # a failed re-run keeps the last good one (atomic overwrite)
      plots:
        - reports/figures/real_${item.scene}.png:
            cache: false
        - reports/figures/real_${item.scene}_tracks.png:
            cache: false
  record_jackal:
    desc: Simulated Jackal mapping drives of the Laboratory and the Corridor (and a drive the other way) as ROS 2 bags (MCAP)
    cmd: python -m stages.record_jackal --out data/bags --metrics reports/stages/record_jackal.json
    deps:
      - reports/stages/check_params.json
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/gravity.py
      - rnr/data/raycast.py
      - rnr/data/resize.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/store.py
      - rnr/data/synthetic.py
      - rnr/data/synthetic_geometry.py
      - rnr/data/textures.py
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/bags.py
      - rnr/localization/__init__.py
      - rnr/localization/pose.py
      - rnr/navigation/__init__.py
      - rnr/navigation/actions.py
      - rnr/navigation/record.py
      - rnr/navigation/sim.py
      - stages/__init__.py
      - stages/_common.py
      - stages/record_jackal.py
    params: [data_seed, synthetic, navigation.robot, navigation.sim, navigation.occupancy, bags]
    outs:
      - data/bags
      - reports/stages/record_jackal.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
  replay_jackal:
    desc: From the mapping bags - RNR-Map++ / RNR-Map and the occupancy map; replay of the recorded drives through the localizer
    cmd: >-
      python -m stages.replay_jackal --bags data/bags --autoencoders models/autoencoder --localizers models/localizer
      --out data/jackal --figure reports/figures/replay_jackal.png --metrics reports/replay.json
    deps:
      - reports/stages/check_params.json
      - data/bags
      - models/autoencoder/false_false.pt
      - models/autoencoder/${weight}_${pe}.pt
      - models/localizer/proposed.pt
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/model.py
      - rnr/baselines
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/gravity.py
      - rnr/data/raycast.py
      - rnr/data/resize.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/store.py
      - rnr/data/synthetic.py
      - rnr/data/synthetic_geometry.py
      - rnr/data/textures.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/localization.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/io
      - rnr/localization
      - rnr/mapping/__init__.py
      - rnr/mapping/encoder.py
      - rnr/mapping/fusion.py
      - rnr/mapping/height_share.py
      - rnr/mapping/positional.py
      - rnr/mapping/registration.py
      - rnr/mapping/weights.py
      - rnr/navigation/__init__.py
      - rnr/navigation/actions.py
      - rnr/navigation/goal_check.py
      - rnr/navigation/keyframes.py
      - rnr/navigation/methods.py
      - rnr/navigation/navigator.py
      - rnr/navigation/occupancy.py
      - rnr/navigation/planner.py
      - rnr/navigation/record.py
      - rnr/navigation/replay.py
      - rnr/navigation/replay_figures.py
      - rnr/navigation/sim.py
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - stages/__init__.py
      - stages/_common.py
      - stages/replay_jackal.py
    params: [data_seed, weight, pe, model, resize, localizer, eval_localization, particle_filter, navigation, bags, inference]
    outs:
      - data/jackal
      - reports/replay.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
    plots:
      - reports/figures/replay_jackal.png:
          cache: false
  record_real_bag:
    desc: A real RGB-D scene (the HoloLens office, a test scene) as a robot's ROS 2 bag (MCAP) - compressed colour, depth at its own resolution, both CameraInfos, wheel odometry with drift and noise, reference poses
    cmd: >-
      python -m stages.record_real_bag --scene ${real_bag.record.scene_root}/${real_bag.record.scene}
      --out data/real_bag --metrics reports/stages/record_real_bag.json
    deps:
      - reports/stages/check_params.json
      - ${real_bag.record.scene_root}/${real_bag.record.scene}
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/gravity.py
      - rnr/data/raycast.py
      - rnr/data/resize.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/store.py
      - rnr/data/synthetic.py
      - rnr/data/synthetic_geometry.py
      - rnr/data/textures.py
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/bags.py
      - rnr/localization/__init__.py
      - rnr/localization/pose.py
      - rnr/navigation/__init__.py
      - rnr/navigation/actions.py
      - rnr/navigation/record.py
      - rnr/navigation/scene_to_bag.py
      - rnr/navigation/sim.py
      - stages/__init__.py
      - stages/_common.py
      - stages/record_real_bag.py
    params: [data_seed, resize, real_bag.topics, real_bag.record]
    outs:
      - data/real_bag
      - reports/stages/record_real_bag.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
  replay_real_bag:
    desc: A real robot log replayed as Table II - RNR-Map / RNR-Map++ maps from its first part (gravity from its depth), the rest localized with the bag's odometry, with and without the particle filter
    cmd: >-
      python -m stages.replay_real_bag --bag data/real_bag --autoencoders models/autoencoder
      --localizers models/localizer --out reports/real_bag.json --figure reports/figures/real_bag.png
    deps:
      - reports/stages/check_params.json
      - data/real_bag
      - models/autoencoder/false_false.pt
      - models/autoencoder/${weight}_${pe}.pt
      - models/localizer/rnr_map.pt
      - models/localizer/proposed.pt
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/model.py
      - rnr/baselines
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/gravity.py
      - rnr/data/raycast.py
      - rnr/data/resize.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/store.py
      - rnr/data/synthetic.py
      - rnr/data/synthetic_geometry.py
      - rnr/data/textures.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/localization.py
      - rnr/evaluation/recon.py
      - rnr/inference
      - rnr/io
      - rnr/localization
      - rnr/mapping/__init__.py
      - rnr/mapping/encoder.py
      - rnr/mapping/fusion.py
      - rnr/mapping/height_share.py
      - rnr/mapping/positional.py
      - rnr/mapping/registration.py
      - rnr/mapping/weights.py
      - rnr/navigation/__init__.py
      - rnr/navigation/actions.py
      - rnr/navigation/goal_check.py
      - rnr/navigation/keyframes.py
      - rnr/navigation/methods.py
      - rnr/navigation/navigator.py
      - rnr/navigation/occupancy.py
      - rnr/navigation/planner.py
      - rnr/navigation/real_bag.py
      - rnr/navigation/record.py
      - rnr/navigation/replay.py
      - rnr/navigation/replay_figures.py
      - rnr/navigation/sim.py
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - rnr/reporting/localization_figures.py
      - stages/__init__.py
      - stages/_common.py
      - stages/replay_real_bag.py
    params: [data_seed, weight, pe, model, resize, localizer, eval_localization, particle_filter, inference, real_bag.topics, real_bag.replay]
    outs:
      - reports/real_bag.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
    plots:
      - reports/figures/real_bag.png:
          cache: false
  navigate:
    desc: Table III - image-goal episodes between every ordered landmark pair, RNR-Nav, RNR-Nav + goal check (beyond the paper) and RNR-Map w/ Optim.; each episode as a bag
    cmd: >-
      python -m stages.navigate --maps data/jackal --autoencoders models/autoencoder --localizers models/localizer
      --episodes data/episodes --figures reports/figures --metrics reports/navigation.json
    deps:
      - reports/stages/check_params.json
      - data/jackal
      - models/autoencoder/false_false.pt
      - models/autoencoder/${weight}_${pe}.pt
      - models/localizer/rnr_map.pt
      - models/localizer/proposed.pt
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/model.py
      - rnr/baselines
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/gravity.py
      - rnr/data/raycast.py
      - rnr/data/resize.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/store.py
      - rnr/data/synthetic.py
      - rnr/data/synthetic_geometry.py
      - rnr/data/textures.py
      - rnr/evaluation/__init__.py
      - rnr/evaluation/localization.py
      - rnr/inference
      - rnr/io
      - rnr/localization
      - rnr/mapping/__init__.py
      - rnr/mapping/encoder.py
      - rnr/mapping/fusion.py
      - rnr/mapping/height_share.py
      - rnr/mapping/positional.py
      - rnr/mapping/registration.py
      - rnr/mapping/weights.py
      - rnr/navigation/__init__.py
      - rnr/navigation/actions.py
      - rnr/navigation/episodes.py
      - rnr/navigation/goal_check.py
      - rnr/navigation/keyframes.py
      - rnr/navigation/map_centre.py
      - rnr/navigation/methods.py
      - rnr/navigation/navigation_figures.py
      - rnr/navigation/navigation_suite.py
      - rnr/navigation/navigator.py
      - rnr/navigation/occupancy.py
      - rnr/navigation/planner.py
      - rnr/navigation/replay_figures.py
      - rnr/navigation/sim.py
      - rnr/navigation/tuning.py
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - stages/__init__.py
      - stages/_common.py
      - stages/navigate.py
    params: [data_seed, weight, pe, model, synthetic, localizer, particle_filter, optim, navigation, bags, inference]
    outs:
      - data/episodes
      - reports/navigation.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
    plots:
      - reports/figures/navigation_trajectories.png:
          cache: false
      - reports/figures/navigation_goal_views.png:
          cache: false
  bench:
    desc: Per-component run times, the localizers' speed ratios (same run, same frame) and scaling curves
    cmd: >-
      python -m stages.bench --out reports/bench.json --table reports/tables/bench_components.md
      --fig-components reports/figures/bench_components.png --fig-scaling reports/figures/bench_scaling.png
    deps:
      - reports/stages/check_params.json
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/device.py
      - rnr/errors.py
      - rnr/geometry.py
      - rnr/model.py
      - rnr/baselines/__init__.py
      - rnr/baselines/loc_nerf.py
      - rnr/baselines/optim_tracking.py
      - rnr/baselines/rays.py
      - rnr/baselines/render_map.py
      - rnr/bench
      - rnr/config
      - rnr/data/__init__.py
      - rnr/data/gravity.py
      - rnr/data/raycast.py
      - rnr/data/resize.py
      - rnr/data/scannet.py
      - rnr/data/scannet_layout.py
      - rnr/data/store.py
      - rnr/data/synthetic.py
      - rnr/data/synthetic_geometry.py
      - rnr/data/textures.py
      - rnr/inference
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/io/tensor_files.py
      - rnr/localization
      - rnr/mapping/__init__.py
      - rnr/mapping/encoder.py
      - rnr/mapping/fusion.py
      - rnr/mapping/height_share.py
      - rnr/mapping/positional.py
      - rnr/mapping/registration.py
      - rnr/mapping/weights.py
      - rnr/navigation/__init__.py
      - rnr/navigation/actions.py
      - rnr/navigation/goal_check.py
      - rnr/navigation/keyframes.py
      - rnr/navigation/navigator.py
      - rnr/navigation/occupancy.py
      - rnr/navigation/planner.py
      - rnr/rendering
      - rnr/reporting/__init__.py
      - rnr/reporting/figures.py
      - rnr/training/__init__.py
      - rnr/training/checkpoint.py
      - rnr/training/distributed.py
      - rnr/training/localizer.py
      - rnr/training/schedule.py
      - stages/__init__.py
      - stages/_common.py
      - stages/bench.py
    params: [data_seed, weight, pe, device, synthetic, resize, model, localizer, particle_filter, loc_nerf, optim, navigation, bench]
    outs:
      - reports/tables/bench_components.md:
          cache: false
      - reports/bench.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
    plots:
      - reports/figures/bench_components.png:
          cache: false
      - reports/figures/bench_scaling.png:
          cache: false
  report:
    desc: reports/metrics.json, Tables II-III and timings (md + tex), reports/README.md with Tables I-III beside the paper and the real scenes' Tables I-II
    cmd: python -m stages.report
    deps:
      - reports/stages/check_params.json
      - reports/recon.json
      - reports/localization.json
      - reports/navigation.json
      - reports/bench.json
      - reports/replay.json
      - reports/real_bag.json
      - reports/real
      - data/prepared/manifest.json
      - reports/stages/prepare_data.json
      - reports/stages/resize.json
      - reports/stages/train_localizer_rnr_map.json
      - reports/stages/train_localizer_proposed.json
      - reports/stages/record_jackal.json
      - reports/stages/record_real_bag.json
      - configs/smoke.yaml
      - configs/paper.yaml
      - rnr/__init__.py
      - rnr/determinism.py
      - rnr/errors.py
      - rnr/config
      - rnr/io/__init__.py
      - rnr/io/atomic.py
      - rnr/reporting/__init__.py
      - rnr/reporting/bench_table.py
      - rnr/reporting/environment.py
      - rnr/reporting/figures.py
      - rnr/reporting/inputs.py
      - rnr/reporting/localization_common.py
      - rnr/reporting/localization_table.py
      - rnr/reporting/navigation_table.py
      - rnr/reporting/reading.py
      - rnr/reporting/real_bag_table.py
      - rnr/reporting/real_table.py
      - rnr/reporting/recon_table.py
      - rnr/reporting/replay_table.py
      - rnr/reporting/report.py
      - stages/__init__.py
      - stages/_common.py
      - stages/report.py
    params:
      - params.yaml:
    outs:
      - reports/README.md:
          cache: false
      - reports/tables/localization.md:
          cache: false
      - reports/tables/localization.tex:
          cache: false
      - reports/tables/navigation.md:
          cache: false
      - reports/tables/navigation.tex:
          cache: false
      - reports/tables/bench.md:
          cache: false
      - reports/tables/replay.md:
          cache: false
      - reports/tables/real_bag.md:
          cache: false
      - reports/tables/bench.tex:
          cache: false
      - reports/details.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
    metrics:
      - reports/metrics.json:
          cache: false
          persist: true  # a failed re-run keeps the last good one (atomic overwrite)
