"""A circle driven at constant speed, either way round."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sandbox.world.level import (
    CircleTrajectory,
)
from sandbox.world.trajectories.base import (
    _TWO_PI,
    held_sample,
    moving_sample,
    require_finite,
)
from sandbox.world.types import ReferenceSample

# --------------------------------------------------------------------------- circle


@dataclass(frozen=True, slots=True)
class CircleReference:
    """A circle at constant speed: r_d = +v/R counter-clockwise, -v/R clockwise.

    Position: (cx + R cos(alpha), cy + R sin(alpha)) with
    alpha = phase + s Omega (t - t0), s = +1 (counter-clockwise) or -1, Omega = v / R.
    Heading: theta = theta0 + s Omega (t - t0), theta0 = phase + s pi/2 wrapped to
    (-pi, pi], so it is unwrapped analytically.

    Attributes:
        spec: the level's circle spec.
        omega_rad_s: the angular rate v / R [rad/s].
        period_s: the time for one lap, 2 pi R / v [s].

    """

    spec: CircleTrajectory
    omega_rad_s: float = field(init=False)
    period_s: float = field(init=False)
    _sign: float = field(init=False, repr=False)
    _phase: float = field(init=False, repr=False)
    _theta0: float = field(init=False, repr=False)
    _center: tuple[float, float] = field(init=False, repr=False)
    _radius: float = field(init=False, repr=False)
    _start: float = field(init=False, repr=False)
    _rate: float = field(init=False, repr=False)  # s Omega [rad/s]

    def __post_init__(self) -> None:
        spec = self.spec
        require_finite(
            "circle", center_m=spec.center_m, radius_m=spec.radius_m, phase_deg=spec.phase_deg
        )
        sign = 1.0 if spec.counter_clockwise else -1.0
        phase = math.radians(spec.phase_deg)
        tangent = phase + sign * math.pi / 2.0
        omega = spec.speed_mps / spec.radius_m
        object.__setattr__(self, "omega_rad_s", omega)
        object.__setattr__(self, "period_s", _TWO_PI / omega)
        object.__setattr__(self, "_sign", sign)
        object.__setattr__(self, "_phase", phase)
        object.__setattr__(self, "_theta0", math.atan2(math.sin(tangent), math.cos(tangent)))
        # the spec's numbers, read once rather than at every sample
        object.__setattr__(self, "_center", tuple(spec.center_m))
        object.__setattr__(self, "_radius", spec.radius_m)
        object.__setattr__(self, "_start", spec.start_time_s)
        object.__setattr__(self, "_rate", sign * omega)

    def sample(self, t: float) -> ReferenceSample:
        """Return the reference at time ``t`` [s]."""
        t = float(t)
        cx, cy = self._center
        radius = self._radius
        tau = max(t - self._start, 0.0)
        turned = self._rate * tau  # [rad]
        alpha = self._phase + turned
        ca, sa = math.cos(alpha), math.sin(alpha)
        x, y = cx + radius * ca, cy + radius * sa
        theta = self._theta0 + turned
        if t < self._start:
            return held_sample(t, x, y, theta)
        w = self._rate
        w2 = self.omega_rad_s**2
        return moving_sample(
            t, x, y, theta, -radius * w * sa, radius * w * ca, -radius * w2 * ca, -radius * w2 * sa
        )
