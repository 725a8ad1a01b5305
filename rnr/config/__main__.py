"""``python -m rnr.config``."""

import sys

from rnr.config.cli import main

sys.exit(main())
