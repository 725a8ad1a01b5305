"""The DVC stage scripts (``python -m stages.<name>``).  Importing ``rnr`` first sets MKL's reproducible mode
(see ``rnr/__init__.py``) before a stage's own imports can run a computation."""

import rnr  # noqa: F401
