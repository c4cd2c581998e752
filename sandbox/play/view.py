"""World metres to window pixels, the scene's colours, and the robot's trail.

:class:`Viewport` maps world metres (x right, y up, origin in the arena's lower-left
corner) into a pixel rectangle (y down) with one scale [px/m] that fits the arena, and is
rebuilt when the window is resized. :class:`Trail` keeps the robot's recent positions.
No pygame here.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sandbox.world.types import Pose

Colour = tuple[int, int, int]
FloatArray = NDArray[np.float64]

BACKGROUND: Colour = (30, 32, 36)
FLOOR: Colour = (236, 233, 224)
GRID_MINOR: Colour = (224, 220, 209)
GRID_MAJOR: Colour = (205, 200, 186)
WALL: Colour = (70, 70, 76)
BUMP_FILL: Colour = (232, 217, 168)
BUMP_EDGE: Colour = (156, 138, 74)
ROCK_FILL: Colour = (140, 140, 140)
ROCK_EDGE: Colour = (64, 64, 64)
REFERENCE: Colour = (40, 110, 200)
REFERENCE_POINT: Colour = (20, 70, 170)
TRAIL: Colour = (205, 45, 35)
ERROR_LINE: Colour = (150, 60, 150)
TRACK: Colour = (45, 45, 48)
TREAD: Colour = (110, 110, 116)
CHASSIS: Colour = (190, 55, 45)
PLATE: Colour = (246, 246, 240)
PLATE_MARK: Colour = (30, 30, 30)
ESTIMATE: Colour = (240, 150, 20)
START: Colour = (60, 160, 80)

GHOST: Colour = (150, 120, 200)

GRID_STEP_M = 0.1
"""Minor grid spacing [m]; every fifth line is a major one (0.5 m)."""

MARGIN_M = 0.06
"""Space kept around the arena [m]."""

TRAIL_SEGMENTS = 8
"""The trail fades in this many steps, oldest (palest) first."""

TREADS_PER_TRACK = 6
"""Tread marks drawn across each track."""


def blend(a: Colour, b: Colour, f: float) -> Colour:
    """The colour a fraction ``f`` of the way from ``a`` to ``b``.

    >>> blend((0, 0, 0), (200, 100, 50), 0.5)
    (100, 50, 25)
    """
    return (
        round(a[0] + (b[0] - a[0]) * f),
        round(a[1] + (b[1] - a[1]) * f),
        round(a[2] + (b[2] - a[2]) * f),
    )


class Viewport:
    """World metres (y up) to pixels (y down) in a rectangle, at one scale that fits.

    Args:
        rect: the pixel rectangle (x, y, width, height) to draw the arena in.
        width_m: arena width [m].
        height_m: arena height [m].
        margin_m: space kept around the arena [m].

    >>> v = Viewport((0, 0, 300, 250), 2.0, 2.0, margin_m=0.25)
    >>> v.scale  # [px/m]
    100.0
    >>> v.point(0.0, 0.0), v.point(2.0, 2.0)  # y up: the top-right corner is row 25
    ((50.0, 225.0), (250.0, 25.0))
    """

    def __init__(
        self,
        rect: tuple[int, int, int, int],
        width_m: float,
        height_m: float,
        margin_m: float = MARGIN_M,
    ) -> None:
        x, y, w, h = rect
        self.rect = rect
        self.scale = max(
            min(w / (width_m + 2.0 * margin_m), h / (height_m + 2.0 * margin_m)), 1e-6
        )  # [px/m]
        self.x0 = x + 0.5 * (w - width_m * self.scale)  # pixel column of x = 0
        self.y0 = y + 0.5 * (h + height_m * self.scale)  # pixel row of y = 0

    def point(self, x: float, y: float) -> tuple[float, float]:
        """The pixel of world point (x, y) [m]."""
        return (self.x0 + x * self.scale, self.y0 - y * self.scale)

    def points(self, xy: FloatArray) -> FloatArray:
        """Pixels of an (n, 2) array of world points [m]."""
        out = np.empty_like(xy)
        out[:, 0] = self.x0 + xy[:, 0] * self.scale
        out[:, 1] = self.y0 - xy[:, 1] * self.scale
        return out

    def length(self, metres: float) -> float:
        """A length in pixels."""
        return metres * self.scale


class Trail:
    """The robot's recent positions [m], a fixed-size ring buffer.

    >>> t = Trail(3)
    >>> for i in range(5):
    ...     t.append(float(i), 0.0)
    >>> t.points()[:, 0].tolist()
    [2.0, 3.0, 4.0]
    """

    def __init__(self, capacity: int = 600) -> None:
        self._xy = np.zeros((capacity, 2))
        self._count = 0
        self._head = 0

    def clear(self) -> None:
        """Forget every point."""
        self._count = 0
        self._head = 0

    def append(self, x: float, y: float) -> None:
        """Add the newest point."""
        self._xy[self._head] = (x, y)
        self._head = (self._head + 1) % len(self._xy)
        self._count = min(self._count + 1, len(self._xy))

    def __len__(self) -> int:
        return self._count

    def points(self) -> FloatArray:
        """The points, oldest first, as an (n, 2) array [m]."""
        if self._count < len(self._xy):
            return self._xy[: self._count]
        return np.roll(self._xy, -self._head, axis=0)


def to_world(body: FloatArray, pose: Pose) -> FloatArray:
    """Body-frame points [m] placed at ``pose``, in the world frame [m]."""
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    out = np.empty_like(body)
    out[:, 0] = pose.x + c * body[:, 0] - s * body[:, 1]
    out[:, 1] = pose.y + s * body[:, 0] + c * body[:, 1]
    return out
