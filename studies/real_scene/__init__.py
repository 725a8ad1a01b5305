"""Table I and Table II's methods on the real RGB-D fixture scene (``studies/real_scene/dvc.yaml``,
``studies/README.md``)."""
