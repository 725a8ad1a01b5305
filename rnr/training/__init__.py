"""Training loops of the pipeline's learned components (resumable, seeded, deterministic on the CPU)."""
