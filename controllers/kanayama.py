"""Kanayama's tracking law: the classic Lyapunov-based unicycle baseline.

Source: Y. Kanayama, Y. Kimura, F. Miyazaki, T. Noguchi, "A stable tracking control
method for an autonomous mobile robot", ICRA 1990.

Errors in the robot frame, reference minus robot (the opposite sign of the paper's e of
eq. 6, so (x_e, y_e, theta_e) = -(e1, e2, e3))::

    x_e =  cos theta (x_r - x) + sin theta (y_r - y)
    y_e = -sin theta (x_r - x) + cos theta (y_r - y)
    theta_e = theta_r - theta

Law, with v_r = u_d and omega_r = r_d::

    v     = v_r cos theta_e + Kx x_e
    omega = omega_r + v_r (Ky y_e + Ktheta sin theta_e)

Lyapunov function V = (x_e^2 + y_e^2) / 2 + (1 - cos theta_e) / Ky (stable for v_r > 0).
Linearised about the path, y_e obeys y'' + v_r Ktheta y' + v_r^2 Ky y = 0: natural
frequency v_r sqrt(Ky), critically damped at Ktheta = 2 sqrt(Ky). theta_e only enters
through sin and cos, so no heading wrap is needed.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from controllers import base
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, TwistCommand, WheelMapping


class Kanayama:
    """Kanayama et al. 1990: v = v_r cos theta_e + Kx x_e, w = w_r + v_r (Ky y_e + Kt sin theta_e).

    Default gains, for the RP6 at reference speeds of about 0.1 m/s: Ky = 64 1/m^2 and
    Ktheta = 16 1/m, Kanayama's own values, which are critically damped
    (Ktheta = 2 sqrt(Ky); keep that relation when changing Ky). The lateral natural
    frequency v_r sqrt(Ky) is 0.8 rad/s at 0.1 m/s (0.64 rad/s at 0.08 m/s), a time
    constant of about 1.25 s, comparable to :class:`~controllers.smc1.Smc1`'s 2.5 s; a
    quarter-turn heading error or a 0.25 m lateral error each ask v_r Ktheta =
    v_r Ky 0.25 = 1.6 rad/s, within the "1-2 rad/s before saturation" budget. Kx = 1 1/s
    instead of Kanayama's 10 1/s: a 0.15 m along-track error asks 0.15 m/s of surge
    correction, within the 0.25 m/s top speed. (Ky = 25, Ktheta = 10 was tried and
    tracked worse in closed loop from large initial errors.)
    """

    class Params(base.Params):
        """Gains of Kanayama's law."""

        kx: float = Field(1.0, ge=0, description="Along-track gain Kx [1/s].")
        ky: float = Field(64.0, gt=0, description="Cross-track gain Ky [1/m^2].")
        ktheta: float = Field(
            16.0,
            ge=0,
            description="Heading gain Ktheta [1/m]; critical damping is 2 sqrt(Ky).",
        )
        mapping: WheelMapping = Field(
            WheelMapping.SIGNED,
            description=(
                "Wheel mapping: 'signed' (U = u, can reverse) or 'paper' (eq. 18 as "
                "printed, U = |u|)."
            ),
        )

    def __init__(self, params: Kanayama.Params | None = None) -> None:
        self.params = params or Kanayama.Params()

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Nothing to reset: the controller is static."""

    def control(self, obs: Observation) -> TwistCommand:
        """Kanayama's law on the robot-frame errors."""
        p = self.params
        ref, pose = obs.reference, obs.pose
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = ref.x - pose.x, ref.y - pose.y
        x_e = c * dx + s * dy
        y_e = -s * dx + c * dy
        theta_e = ref.theta - pose.theta
        v_r, w_r = ref.u_d, ref.r_d
        v = v_r * math.cos(theta_e) + p.kx * x_e
        w = w_r + v_r * (p.ky * y_e + p.ktheta * math.sin(theta_e))
        return TwistCommand(v, 0.0, w, p.mapping)
