"""Pure pursuit: steer along the circular arc that reaches a point ahead on the reference.

Source: R. C. Coulter, "Implementation of the Pure Pursuit Path Tracking Algorithm",
Carnegie Mellon University, CMU-RI-TR-92-01, 1992.

The controller sees one reference sample (position, heading, u_d, r_d), not the whole
path, so the goal point is taken on the reference's osculating circle, an arc length L
ahead of the reference point. With kappa_d = r_d / u_d, in the reference frame::

    goal = (sin(kappa_d L) / kappa_d, (1 - cos(kappa_d L)) / kappa_d)

(the straight segment (L, 0) when kappa_d = 0). In the robot frame the goal lies at
distance l and bearing alpha; the arc through the robot, tangent to its heading, that
ends at the goal has curvature (Coulter's eq. for the steering curvature)::

    kappa = 2 sin(alpha) / l

On the reference, l is the chord c = 2 sin(kappa_d L / 2) / kappa_d and alpha =
kappa_d L / 2, so kappa = kappa_d exactly: no steady-state error on a circle.

The reference is a trajectory in time, so the speed also closes the along-track gap:
the robot speeds up when the goal is farther than the chord::

    u = g clip(u_d + k_v (l - c), 0, u_max),   g = clip(2 cos alpha, 0, 1)
    r = g 2 u sin(alpha) / l + (1 - g) omega_turn sign(alpha)

While the goal is within 60 degrees of the heading, g = 1 and this is pure pursuit
(r = kappa u); beyond 90 degrees the robot stops and turns towards the goal at
omega_turn, and in between the two blend.
The lookahead is L = L0 + T_L u_d
(speed-scaled when T_L > 0).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from controllers import base
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, ReferenceSample, TwistCommand


def arc_point(ref: ReferenceSample, arc_m: float) -> tuple[float, float, float]:
    """The point an arc length ``arc_m`` ahead on the reference's osculating circle.

    Returns (x, y, heading) in the world frame [m, m, rad].

    >>> from sandbox.world.types import ReferenceSample
    >>> ref = ReferenceSample(0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0)
    >>> arc_point(ref, 0.5)
    (0.5, 0.0, 0.0)
    """
    kappa = ref.r_d / ref.u_d if ref.u_d > 1e-9 else 0.0
    phi = kappa * arc_m
    if abs(phi) < 1e-9:
        ahead, left = arc_m, 0.0
    else:
        ahead, left = math.sin(phi) / kappa, (1.0 - math.cos(phi)) / kappa
    c, s = math.cos(ref.theta), math.sin(ref.theta)
    return ref.x + c * ahead - s * left, ref.y + s * ahead + c * left, ref.theta + phi


def chord(kappa: float, arc_m: float) -> float:
    """Chord length of an arc of length ``arc_m`` and curvature ``kappa`` [m]."""
    half = 0.5 * kappa * arc_m
    return arc_m if abs(half) < 1e-9 else abs(2.0 * math.sin(half) / kappa)


class PurePursuit:
    """Coulter 1992: kappa = 2 sin(alpha) / l towards a goal L ahead on the reference."""

    class Params(base.Params):
        """Lookahead and speed gains of pure pursuit."""

        lookahead_m: float = Field(
            0.25, gt=0, le=2.0, description="Constant part L0 of the lookahead arc [m]."
        )
        lookahead_time_s: float = Field(
            0.0,
            ge=0,
            le=10.0,
            description="Speed-scaled part T_L of the lookahead, L = L0 + T_L u_d [s].",
        )
        kv: float = Field(
            1.0, ge=0, le=20.0, description="Gain k_v on the goal distance error l - c [1/s]."
        )
        turn_rate_radps: float = Field(
            1.0,
            gt=0,
            le=20.0,
            description="Yaw rate omega_turn when the goal is beside or behind [rad/s].",
        )

    def __init__(self, params: PurePursuit.Params | None = None) -> None:
        self.params = params or PurePursuit.Params()
        self._u_max = math.inf

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Remember the top belt speed (the surge cap)."""
        self._u_max = spec.max_track_speed_mps

    def control(self, obs: Observation) -> TwistCommand:
        """The pure-pursuit arc towards the goal point."""
        p, ref, pose = self.params, obs.reference, obs.pose
        lookahead = p.lookahead_m + p.lookahead_time_s * ref.u_d
        gx, gy, _ = arc_point(ref, lookahead)
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = gx - pose.x, gy - pose.y
        ahead, left = c * dx + s * dy, -s * dx + c * dy
        dist = max(math.hypot(ahead, left), 1e-6)
        alpha = math.atan2(left, ahead)
        kappa_d = ref.r_d / ref.u_d if ref.u_d > 1e-9 else 0.0
        gate = min(1.0, max(0.0, 2.0 * math.cos(alpha)))
        u = gate * min(self._u_max, max(0.0, ref.u_d + p.kv * (dist - chord(kappa_d, lookahead))))
        r = gate * 2.0 * u * math.sin(alpha) / dist
        r += (1.0 - gate) * math.copysign(p.turn_rate_radps, alpha)
        return TwistCommand(u, 0.0, r)
