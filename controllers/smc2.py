"""Second-strategy sliding-mode controller: the robot with sway (eq. 3, 13-16).

Source: M. Alhelou, A. Dib, C. Albitar, "Trajectory Tracking for Skid-Steering Mobile
Robots using Sliding-Mode Control", ASCC 2015, section III-B; docs/paper.md
section 3 (correct as printed, with a caveat).

u_d, v_d, r_d are the reference's velocities in the reference's *own* body frame
(``ReferenceSample.u_d, v_d, r_d``; the paper's "u_d = dx_d, v_d = dy_d" only holds in
that frame). With the kinematics of eq. (3), dx = u cos theta - v sin theta,
dy = u sin theta + v cos theta, dtheta = r, for robot and reference alike, the errors of
eq. (6) obey (eq. 15, re-derived)::

    de1 = r e2 - u_d cos e3 + u - v_d sin e3
    de2 = -r e1 - v_d cos e3 + v + u_d sin e3
    de3 = r - r_d

With s = e (eq. 13) and the reaching law ds_i = w_i := -k_i s_i - q_i sat(s_i / phi_i)
(eq. 14, with a boundary layer), the laws are eq. (16)::

    r = r_d + w3
    v = r e1 - u_d sin e3 + v_d cos e3 + w2
    u = -r e2 + v_d sin e3 + u_d cos e3 + w1

Caveat (docs/paper.md, second strategy and wheel mapping): a skid-steer robot cannot
choose its sway, which is v = -x_ICRv r by the mechanics; the default mapping is the
paper's eq. (18), U = sqrt(u^2 + v^2), which turns the commanded sway into forward speed.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from controllers import base
from controllers.smc1 import reaching_rate, tracking_error
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, TwistCommand, WheelMapping


class Smc2:
    """Second strategy, eq. (13)-(16): commands (u, v, r), mapped by eq. (18).

    Default gains, for the RP6 (top speed 0.25 m/s, reference speeds about 0.1 m/s):
    k1 = k2 = 0.5 1/s, q1 = q2 = 0.02 m/s, phi1 = phi2 = 0.02 m for the position errors (a
    0.3 m error asks about 0.17 m/s of correction; 1.5 1/s inside the 2 cm layer), and
    k3 = 1 1/s, q3 = 0.1 rad/s, phi3 = 0.1 rad for the heading (a quarter-turn error asks
    about 1.7 rad/s): the same per-axis choices as :class:`~controllers.smc1.Smc1`, so the
    two strategies are compared at equal reaching rates.
    """

    class Params(base.Params):
        """Gains of the second-strategy sliding-mode controller."""

        k1: float = Field(0.5, ge=0, description="Proportional gain on s1 = e1 [1/s].")
        k2: float = Field(0.5, ge=0, description="Proportional gain on s2 = e2 [1/s].")
        k3: float = Field(1.0, ge=0, description="Proportional gain on s3 = e3 [1/s].")
        q1: float = Field(0.02, ge=0, description="Switching gain on s1 [m/s].")
        q2: float = Field(0.02, ge=0, description="Switching gain on s2 [m/s].")
        q3: float = Field(0.1, ge=0, description="Switching gain on s3 [rad/s].")
        phi1: float = Field(0.02, gt=0, description="Boundary-layer half-width for s1 [m].")
        phi2: float = Field(0.02, gt=0, description="Boundary-layer half-width for s2 [m].")
        phi3: float = Field(0.1, gt=0, description="Boundary-layer half-width for s3 [rad].")
        wrap_heading: bool = Field(
            True, description="Wrap e3 = theta - theta_d to [-pi, pi) (turn the short way)."
        )
        mapping: WheelMapping = Field(
            WheelMapping.PAPER,
            description=(
                "Wheel mapping: 'paper' (eq. 18 as printed, U = |(u, v)| >= 0) or 'signed' "
                "(U = sign(u) |(u, v)|, can reverse)."
            ),
        )

    def __init__(self, params: Smc2.Params | None = None) -> None:
        self.params = params or Smc2.Params()

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Nothing to reset: the controller is static."""

    def control(self, obs: Observation) -> TwistCommand:
        """Eq. (16): r first, then v and u."""
        p = self.params
        ref = obs.reference
        err = tracking_error(obs, p.wrap_heading)
        s1, s2, s3 = err.e1, err.e2, err.e3  # eq. (13)
        w1 = reaching_rate(s1, p.k1, p.q1, p.phi1)  # eq. (14)
        w2 = reaching_rate(s2, p.k2, p.q2, p.phi2)  # eq. (14)
        w3 = reaching_rate(s3, p.k3, p.q3, p.phi3)  # eq. (14)
        c3, sn3 = math.cos(err.e3), math.sin(err.e3)
        r = ref.r_d + w3  # eq. (16)
        v = r * err.e1 - ref.u_d * sn3 + ref.v_d * c3 + w2  # eq. (16)
        u = -r * err.e2 + ref.v_d * sn3 + ref.u_d * c3 + w1  # eq. (16)
        return TwistCommand(u, v, r, p.mapping)
