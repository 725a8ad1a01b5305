"""RNR-Nav reproduction: RNR-Map++ mapping, localization and navigation, staged with DVC."""

import os

# MKL's conditional numerical reproducibility.  Unpinned, MKL picks its code path at run time, and the map
# encoder's float results changed from run to run when other processes loaded the CPU (seen as different
# map bits and particle-filter metrics between two seeded smoke runs).  AUTO pins the best path for this
# CPU: the same bits as a quiet unpinned run, whatever the load (COMPATIBLE would also match across CPU
# generations but makes GEMMs about 3x slower).  MKL reads this at its first call, so it only has to be
# set before any computation (importing torch first is fine).  A value the user set is kept.
os.environ.setdefault("MKL_CBWR", "AUTO")

from rnr.determinism import warm_up_vector_math  # noqa: E402  (after MKL_CBWR, before any computation)

warm_up_vector_math()

__version__ = "0.1.0"
