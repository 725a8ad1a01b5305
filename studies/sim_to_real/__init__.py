"""Sim-to-real study: training changes measured on the real scenes of ``data.real`` (issue 38, item 3)."""
