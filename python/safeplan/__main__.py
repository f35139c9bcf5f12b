"""Run the command line with ``python -m safeplan``."""

import sys

from .cli import main

sys.exit(main())
