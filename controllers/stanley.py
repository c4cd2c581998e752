"""Stanley: heading plus cross-track steering, adapted to a skid-steer robot.

Source: S. Thrun et al., "Stanley: The robot that won the DARPA Grand Challenge",
J. Field Robotics 23(9), 2006, section 9.2 (the steering law).

Stanley steers its front wheels by the heading error plus the arctangent of the
front-axle cross-track error over the speed::

    delta = psi + atan(k e / (k_s + u))

A skid-steer robot has no steering wheels, so the law is applied to a virtual bicycle:
its rear axle is the robot's pose point and its front axle the point F a wheelbase l
ahead; a steering angle delta becomes the yaw rate of that bicycle, r = u tan(delta) / l.
The reference gets a front axle too, F_d = the reference point plus l along the reference
heading, so that on the reference the errors vanish and the feedforward steering
delta_ff = atan(l kappa_d) (kappa_d = r_d / u_d) gives r = r_d exactly::

    psi   = wrap(theta_d - theta)                                   heading error
    e     = -sin(theta_d) (F_x - F_d,x) + cos(theta_d) (F_y - F_d,y)  F left of F_d
    delta = clip(delta_ff + psi - atan(k e / (k_s + u)), +-delta_max)
    r     = u tan(delta) / l

Linearised about a straight reference, e' = u (theta - theta_d) + l r = -k e: the front-axle error
decays at the rate k whatever the speed, Stanley's defining property, and the heading
follows with the time constant l / u.

The surge closes the along-track error x_e of the pose point (reference minus robot, in
the robot frame), as Kanayama's law does, and never drops below u_min, since a bicycle
cannot turn standing still::

    u = clip(u_d cos(psi) + k_x x_e, u_min, u_max)
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from controllers import base
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, TwistCommand, wrap_angle


class Stanley:
    """Thrun et al. 2006 on a virtual bicycle: delta = psi + atan(k e / (k_s + u))."""

    class Params(base.Params):
        """Gains of the Stanley law."""

        k: float = Field(1.0, gt=0, le=20.0, description="Cross-track gain k [1/s].")
        k_soft: float = Field(
            0.02, gt=0, le=1.0, description="Softening speed k_s in atan(k e / (k_s + u)) [m/s]."
        )
        wheelbase_m: float = Field(
            0.1, gt=0, le=1.0, description="Virtual wheelbase l: the front point's lead [m]."
        )
        max_steer_rad: float = Field(
            1.2, gt=0, lt=0.5 * math.pi, description="Steering limit delta_max [rad]."
        )
        kx: float = Field(1.0, ge=0, le=20.0, description="Along-track gain k_x [1/s].")
        min_speed_mps: float = Field(
            0.03, ge=0, le=0.5, description="Lowest surge u_min, so the robot can turn [m/s]."
        )

    def __init__(self, params: Stanley.Params | None = None) -> None:
        self.params = params or Stanley.Params()
        self._u_max = math.inf

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Remember the top belt speed (the surge cap)."""
        self._u_max = spec.max_track_speed_mps

    def control(self, obs: Observation) -> TwistCommand:
        """Stanley's steering law on the virtual bicycle."""
        p, ref, pose = self.params, obs.reference, obs.pose
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        cd, sd = math.cos(ref.theta), math.sin(ref.theta)
        dx, dy = ref.x - pose.x, ref.y - pose.y
        x_e = c * dx + s * dy
        psi = wrap_angle(ref.theta - pose.theta)
        u = min(self._u_max, max(p.min_speed_mps, ref.u_d * math.cos(psi) + p.kx * x_e))
        lead = p.wheelbase_m
        fx, fy = -dx + lead * (c - cd), -dy + lead * (s - sd)  # F - F_d
        e = -sd * fx + cd * fy
        kappa_d = ref.r_d / ref.u_d if ref.u_d > 1e-9 else 0.0
        delta = math.atan(lead * kappa_d) + psi - math.atan(p.k * e / (p.k_soft + u))
        delta = max(-p.max_steer_rad, min(p.max_steer_rad, delta))
        return TwistCommand(u, 0.0, u * math.tan(delta) / lead)
