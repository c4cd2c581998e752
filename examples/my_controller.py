"""A custom controller: pure pursuit of a "carrot" that runs ahead of the reference.

Run it with::

    skidsteer run levels/paper-circle.toml --controller examples/my_controller.py:MyController
    skidsteer run paper-circle -c examples/my_controller.py:MyController -p lookahead_s=1.5

A controller is any class with two methods (``controllers.base.Controller``):

- ``reset(spec, rng)`` once at the start of a run: ``spec`` is the robot
  (``sandbox.world.robot.RobotSpec``: dimensions [m], mass [kg], wheel radius [m], top wheel
  speed [rad/s], ...), ``rng`` a seeded ``numpy.random.Generator`` for any randomness;
- ``control(obs)`` at every control step (``timing.control_hz``, 50 Hz by default) with a
  ``sandbox.world.types.Observation``; it returns a ``TwistCommand(u [m/s], v [m/s], r [rad/s])``
  or ``WheelSpeeds(left, right)`` [rad/s].

Tunable parameters go in a nested ``Params`` pydantic model (subclass
``controllers.base.Params``): every field needs a default; ``--param NAME=VALUE`` and the
level's ``[controller.tuning.<spec>]`` table set them, and unknown names are rejected.

The law (pure pursuit, Coulter 1992, with a proportional speed loop):

1. The carrot is where the reference will be ``lookahead_s`` seconds from now, by a
   second-order extrapolation: p_c = p_d + T dp_d + T^2/2 ddp_d (exact to O(T^3)).
2. The robot steers along the circular arc through the carrot that is tangent to its
   heading: curvature kappa = 2 y_c / (x_c^2 + y_c^2), with (x_c, y_c) the carrot in the
   body frame (x forward, y left).
3. Its speed is the reference speed plus a proportional correction of the along-track
   gap: u = u_d + k_speed x_e, clipped to [0, top speed]; then r = u kappa.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from controllers.base import Params
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, TwistCommand


class MyController:
    """Pure pursuit of a carrot lookahead_s ahead of the reference, proportional speed."""

    class Params(Params):
        """Tunable parameters: fields with defaults, bounds and units."""

        lookahead_s: float = Field(
            1.0, gt=0, description="How far ahead of the reference the carrot runs [s]."
        )
        k_speed: float = Field(
            1.0, ge=0, description="Speed gain on the along-track gap to the reference [1/s]."
        )
        turn_rate: float = Field(
            1.0, gt=0, description="Turn-on-the-spot rate while the carrot is behind [rad/s]."
        )

    def __init__(self, params: MyController.Params | None = None) -> None:
        # The runner builds the class as MyController(MyController.Params(...)).
        self.params = params or MyController.Params()
        self.top_speed = 0.0

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Start a run: remember the robot's top belt speed R W_max [m/s]."""
        self.top_speed = spec.max_track_speed_mps

    def control(self, obs: Observation) -> TwistCommand:
        """Steer along the arc through the carrot; speed up or slow down to keep pace."""
        p = self.params
        ref, pose = obs.reference, obs.pose  # world frame [m], headings [rad]
        t = p.lookahead_s

        # 1. The carrot, extrapolated from the reference's derivatives [m].
        carrot_x = ref.x + t * ref.dx + 0.5 * t * t * ref.ddx
        carrot_y = ref.y + t * ref.dy + 0.5 * t * t * ref.ddy

        # World -> body frame (x forward, y left): rotate by -theta.
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = carrot_x - pose.x, carrot_y - pose.y
        x_c, y_c = c * dx + s * dy, -s * dx + c * dy

        # 4. Carrot behind: turn on the spot towards it (u = 0, |r| = turn_rate).
        if x_c < 0.0:
            return TwistCommand(0.0, 0.0, math.copysign(p.turn_rate, y_c))

        # 2. Curvature of the arc through the carrot, tangent to the heading [1/m].
        kappa = 2.0 * y_c / max(x_c * x_c + y_c * y_c, 1e-6)

        # 3. Along-track gap (positive: the reference is ahead) and the speed [m/s].
        gap = c * (ref.x - pose.x) + s * (ref.y - pose.y)
        u = min(max(ref.u_d + p.k_speed * gap, 0.0), self.top_speed)

        # A body twist; the runner maps it to wheel speeds (eq. 18-19) and saturates.
        return TwistCommand(u, 0.0, u * kappa)
