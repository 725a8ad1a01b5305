"""RNR-Nav reproduction: RNR-Map++ mapping, localization and navigation, staged with DVC."""

__version__ = "0.1.0"
