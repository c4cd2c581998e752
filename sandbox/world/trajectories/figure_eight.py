"""A figure-eight (lemniscate of Gerono) with a given mean speed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sandbox.world.level import (
    FigureEightTrajectory,
)
from sandbox.world.trajectories.base import (
    _FIGURE_EIGHT_QUADRATURE_POINTS,
    _TWO_PI,
    held_sample,
    moving_sample,
    require_finite,
)
from sandbox.world.types import ReferenceSample

# --------------------------------------------------------------------------- figure-eight


@dataclass(frozen=True, slots=True)
class FigureEightReference:
    """A lemniscate of Gerono of extents w x h, crossing itself at ``center_m``.

    x = cx + (w/2) sin(phi), y = cy + (h/2) sin(2 phi), phi = Omega (t - t0). It starts at
    the crossing heading up and to the right, drives the right lobe clockwise and the left
    lobe counter-clockwise. Omega = 2 pi v / L, where L is the length of one lap (computed
    once, numerically), so the *mean* speed over a lap is ``speed_mps``; the speed varies
    along the lap. Derivatives are analytic.

    Heading: the tangent never points straight up (dx = 0 only where
    dy = -h Omega < 0), so atan2(dy, dx) taken in (-3 pi/2, pi/2] is continuous; the
    figure-eight turns by zero per lap, so this is the unwrapped heading for all t.

    Attributes:
        spec: the level's figure-eight spec.
        lap_length_m: the length of one lap L [m].
        omega_rad_s: the parameter rate Omega [rad/s].
        period_s: the time for one lap, 2 pi / Omega [s].

    """

    spec: FigureEightTrajectory
    lap_length_m: float = field(init=False)
    omega_rad_s: float = field(init=False)
    period_s: float = field(init=False)

    def __post_init__(self) -> None:
        spec = self.spec
        require_finite(
            "figure_eight", center_m=spec.center_m, width_m=spec.width_m, height_m=spec.height_m
        )
        phi = np.linspace(0.0, _TWO_PI, _FIGURE_EIGHT_QUADRATURE_POINTS, endpoint=False)
        dx_dphi = 0.5 * spec.width_m * np.cos(phi)
        dy_dphi = spec.height_m * np.cos(2.0 * phi)
        length = float(np.mean(np.hypot(dx_dphi, dy_dphi))) * _TWO_PI
        omega = _TWO_PI * spec.speed_mps / length
        object.__setattr__(self, "lap_length_m", length)
        object.__setattr__(self, "omega_rad_s", omega)
        object.__setattr__(self, "period_s", _TWO_PI / omega)

    def sample(self, t: float) -> ReferenceSample:
        """Return the reference at time ``t`` [s]."""
        t = float(t)
        spec = self.spec
        cx, cy = spec.center_m
        half_w, half_h = 0.5 * spec.width_m, 0.5 * spec.height_m
        omega = self.omega_rad_s
        phi = omega * max(t - spec.start_time_s, 0.0)
        s1, c1 = math.sin(phi), math.cos(phi)
        s2, c2 = math.sin(2.0 * phi), math.cos(2.0 * phi)
        dx, dy = half_w * omega * c1, 2.0 * half_h * omega * c2
        theta = math.atan2(dy, dx)
        if theta > math.pi / 2.0:
            theta -= _TWO_PI
        x, y = cx + half_w * s1, cy + half_h * s2
        if t < spec.start_time_s:
            return held_sample(t, x, y, theta)
        ddx, ddy = -half_w * omega**2 * s1, -4.0 * half_h * omega**2 * s2
        return moving_sample(t, x, y, theta, dx, dy, ddx, ddy)
