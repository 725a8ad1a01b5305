"""Research studies: DVC pipelines of their own (``studies/<name>/dvc.yaml``) beside the main ``dvc.yaml``.

Each runs from the repository root (``wdir: ../..``) as ``python -m studies.<name>.<script>``, reads the main
``params.yaml`` and ``data/resized``, changes only its own axis in memory and writes under ``studies/<name>/``.
See ``studies/README.md``."""
