"""The sim-to-real study's name."""

STUDY = "sim_to_real"
