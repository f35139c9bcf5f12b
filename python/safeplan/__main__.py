"""Run the command line with ``python -m safeplan``."""

import sys

from .app.cli import main

sys.exit(main())
