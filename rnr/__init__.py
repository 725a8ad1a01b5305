"""RNR-Nav reproduction: RNR-Map++ mapping, localization and navigation, staged with DVC."""

import os

# MKL's conditional numerical reproducibility: with its default dispatch, float results of the map
# encoder changed from run to run when other processes loaded the CPU (seen as different map bits and
# particle-filter metrics between two seeded smoke runs); in COMPATIBLE mode they are bit-identical and
# the same across CPU generations.  MKL reads this at its first call, so it only has to be set before
# any computation (importing torch first is fine).  A value the user set is kept.
os.environ.setdefault("MKL_CBWR", "COMPATIBLE")

__version__ = "0.1.0"
