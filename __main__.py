"""``python -m towerskel``: the command line (see ``towerskel --help``)."""

import sys

from .core.cli import main

sys.exit(main())
