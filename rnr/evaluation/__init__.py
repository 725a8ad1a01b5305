"""Evaluation of maps, localization and navigation against ground truth."""
