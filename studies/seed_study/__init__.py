"""Table I over training seeds (``studies/seed_study/dvc.yaml``, ``studies/README.md``)."""
