"""``python -m sandbox.tools.sweep``: the ``sweep`` subcommand on its own."""

import sys

from sandbox.cli.sweep import main

sys.exit(main())
