"""The ``skidsteer`` command line.

:mod:`sandbox.cli.main` builds the parser and dispatches, :mod:`sandbox.cli.options` holds
what every command shares, and the larger commands have a module each.
"""

from sandbox.cli.main import main

__all__ = ["main"]
