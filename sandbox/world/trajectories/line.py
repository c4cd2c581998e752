"""A straight line driven at constant speed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sandbox.world.level import (
    LineTrajectory,
)
from sandbox.world.trajectories.base import (
    held_sample,
    moving_sample,
    require_finite,
)
from sandbox.world.types import ReferenceSample

# --------------------------------------------------------------------------- line


@dataclass(frozen=True, slots=True)
class LineReference:
    """A straight line from ``spec.start_m`` along ``spec.heading_deg``, at constant speed.

    Attributes:
        spec: the level's line spec.

    """

    spec: LineTrajectory
    _cos: float = field(init=False, repr=False)
    _sin: float = field(init=False, repr=False)
    _theta: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        spec = self.spec
        require_finite("line", start_m=spec.start_m, heading_deg=spec.heading_deg)
        heading = math.radians(spec.heading_deg)
        cos, sin = math.cos(heading), math.sin(heading)
        object.__setattr__(self, "_cos", cos)
        object.__setattr__(self, "_sin", sin)
        object.__setattr__(self, "_theta", math.atan2(sin, cos))

    def sample(self, t: float) -> ReferenceSample:
        """Return the reference at time ``t`` [s]; the heading is constant, in (-pi, pi]."""
        t = float(t)
        x0, y0 = self.spec.start_m
        tau = t - self.spec.start_time_s
        if tau < 0.0:
            return held_sample(t, x0, y0, self._theta)
        v = self.spec.speed_mps
        dist = v * tau
        return moving_sample(
            t,
            x0 + dist * self._cos,
            y0 + dist * self._sin,
            self._theta,
            v * self._cos,
            v * self._sin,
            0.0,
            0.0,
        )
