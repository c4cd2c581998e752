"""``python -m sandbox.sweep``: the ``sweep`` subcommand on its own."""

import sys

from sandbox.sweep.cli import main

sys.exit(main())
