"""The feedforward controller: the reference's own velocities, no feedback.

It shows what the robot does with no correction at all: on the kinematic backend with
x_ICRv = 0 it follows the reference exactly from a start on the path; on the physics
backend, track slip makes it drift (the effective gauge is chi d, not d).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from controllers import base
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, TwistCommand, WheelMapping


class Feedforward:
    """Reference velocities only: u = u_d, v = 0, r = r_d (no feedback)."""

    class Params(base.Params):
        """The wheel mapping only: there are no gains."""

        mapping: WheelMapping = Field(
            WheelMapping.SIGNED,
            description="Wheel mapping: 'signed' (U = u) or 'paper' (eq. 18, U = |u|).",
        )

    def __init__(self, params: Feedforward.Params | None = None) -> None:
        self.params = params or Feedforward.Params()

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Nothing to reset."""

    def control(self, obs: Observation) -> TwistCommand:
        """U = u_d, r = r_d, mapped by eq. (19)."""
        ref = obs.reference
        return TwistCommand(ref.u_d, 0.0, ref.r_d, self.params.mapping)
