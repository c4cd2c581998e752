"""``python -m sandbox``: the ``skidsteer`` command line."""

import sys

from sandbox.cli import main

sys.exit(main())
