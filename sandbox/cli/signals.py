"""SIGINT and SIGTERM: both stop a command the way Ctrl-C does, with exit code 130.

Python turns SIGINT into ``KeyboardInterrupt``; while a command runs, SIGTERM does the
same, so one ``except KeyboardInterrupt`` keeps what finished for either signal. Worker
processes of a sweep put SIGTERM back to its default (``sandbox.tools.sweep.execute``).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

EXIT_INTERRUPTED = 130
"""Exit code of a command stopped by SIGINT or SIGTERM (128 + SIGINT, as shells do)."""


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM handler: stop the way Ctrl-C does (``KeyboardInterrupt``)."""
    raise KeyboardInterrupt


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While the block runs, SIGTERM raises ``KeyboardInterrupt`` like SIGINT does.

    Outside the main thread (where signal handlers cannot be set) it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
