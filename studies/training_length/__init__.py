"""Table I against training length (``studies/training_length/dvc.yaml``, ``studies/README.md``)."""
