"""The trajectory protocol, the sample builders every kind shares, and numerical constants."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from sandbox.world.types import ReferenceSample

FloatArray = NDArray[np.float64]


_TWO_PI = 2.0 * math.pi
_FIGURE_EIGHT_QUADRATURE_POINTS = 4096  # periodic trapezoid rule: spectrally accurate
_SPLINE_SUBDIVISIONS = 32  # arc-length table nodes per spline segment
_GAUSS_ORDER = 8  # Gauss-Legendre points per arc-length sub-interval
_MIN_CHORD_M = 1e-6  # [m] shorter gaps between consecutive waypoints are rejected
_MIN_PARAMETRIC_SPEED = 1e-2  # [-] |dp/dsigma| below this is a (near) cusp: rejected
_MAX_TABLE_TURN_RAD = math.pi / 4  # [rad] largest heading change between table nodes
_NEWTON_MAX_ITERATIONS = 8


@runtime_checkable
class Trajectory(Protocol):
    """A reference trajectory: anything that can be sampled at a time."""

    def sample(self, t: float) -> ReferenceSample:
        """Return the reference at time ``t`` [s]; a pure function of ``t``."""
        ...


# --------------------------------------------------------------------------- helpers


def moving_sample(
    t: float, x: float, y: float, theta: float, dx: float, dy: float, ddx: float, ddy: float
) -> ReferenceSample:
    """Build a sample in motion: u_d, r_d (eq. 10-11) and du_d from the derivatives."""
    speed_sq = dx * dx + dy * dy
    u_d = math.sqrt(speed_sq)  # eq. (10)
    r_d = (ddy * dx - ddx * dy) / speed_sq if speed_sq > 0.0 else 0.0  # eq. (11)
    du_d = (dx * ddx + dy * ddy) / u_d if u_d > 0.0 else 0.0
    # positional: the hot path of every control step (fields in ReferenceSample's order)
    return ReferenceSample(t, x, y, theta, dx, dy, ddx, ddy, u_d, 0.0, r_d, du_d)


def held_sample(t: float, x: float, y: float, theta: float) -> ReferenceSample:
    """Build a sample at rest: every derivative, u_d, r_d and du_d zero."""
    return ReferenceSample(
        t=t,
        x=x,
        y=y,
        theta=theta,
        dx=0.0,
        dy=0.0,
        ddx=0.0,
        ddy=0.0,
        u_d=0.0,
        v_d=0.0,
        r_d=0.0,
        du_d=0.0,
    )


def require_finite(kind: str, **values: float | Sequence[float]) -> None:
    """Raise ValueError naming the trajectory kind and the field when a value is not finite."""
    for name, value in values.items():
        if not np.all(np.isfinite(np.asarray(value, dtype=np.float64))):
            raise ValueError(f"{kind} trajectory: {name} must be finite (got {value!r})")
