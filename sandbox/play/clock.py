"""Frame pacing: the clock that spaces the window's frames, and the simulation speeds.

The frame clock is a seam: :class:`RealClock` waits for the next frame, :class:`FixedClock`
returns a fixed interval at once (tests and benchmarks). The simulation itself keeps its
fixed control step whatever the frame times are (see :mod:`sandbox.play.app`).
"""

from __future__ import annotations

import time
from typing import Protocol

import pygame

FPS = 60
"""Target frame rate [1/s]."""

MAX_FRAME_GAP_S = 0.1
"""Real time a frame may account for at most [s]; longer stalls are not caught up."""

SPEEDS = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
"""Simulation speeds that +/- step through [-]."""


class FrameClock(Protocol):
    """Paces frames and reports the real time between them."""

    def tick(self) -> float:
        """Wait for the next frame; the time since the previous tick [s] (0 the first time)."""
        ...


class RealClock:
    """Waits with pygame's clock to cap the frame rate; measures with ``perf_counter``."""

    def __init__(self, fps: int = FPS) -> None:
        self.fps = fps
        self._clock = pygame.time.Clock()
        self._last: float | None = None

    def tick(self) -> float:
        """Wait for the next frame; the real time since the previous tick [s]."""
        self._clock.tick(self.fps)
        now = time.perf_counter()
        elapsed = 0.0 if self._last is None else now - self._last
        self._last = now
        return elapsed


class FixedClock:
    """Never waits: every frame is ``dt`` seconds after the previous one (tests, benchmarks)."""

    def __init__(self, dt: float = 1.0 / FPS) -> None:
        self.dt = dt

    def tick(self) -> float:
        """The fixed frame interval [s]."""
        return self.dt


def next_speed(speed: float, direction: int) -> float:
    """The next speed in ``SPEEDS`` up (+1) or down (-1) from ``speed``.

    >>> next_speed(1.0, +1), next_speed(1.0, -1), next_speed(16.0, +1)
    (2.0, 0.5, 16.0)
    """
    if direction > 0:
        faster = [s for s in SPEEDS if s > speed + 1e-12]
        return faster[0] if faster else SPEEDS[-1]
    slower = [s for s in SPEEDS if s < speed - 1e-12]
    return slower[-1] if slower else SPEEDS[0]
