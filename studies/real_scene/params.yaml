# The real-scene study's own settings (studies/README.md); every other param is the main params.yaml's.
fixture:
  root: ../shared/fixtures/scannet_sun3d_studyroom/export  # from the repository root: the shared fixtures beside the clone
  scene: scene_sun3d_studyroom
