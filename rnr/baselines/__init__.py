"""Baselines behind the same ``Localizer`` interface: Loc-NeRF and RNR-Map's optimisation-based tracking."""
