"""``python -m robotadapt``: the same command line as the ``robotadapt`` script."""

import sys

from .cli import main

sys.exit(main())
