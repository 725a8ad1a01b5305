"""Localization on RNR-Map++ (Section IV-B): query maps, rotations (eq. 8), correlation, heatmaps,
the particle filter (eq. 9) and the online ``Localizer``."""
