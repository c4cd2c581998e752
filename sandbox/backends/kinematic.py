"""The paper's kinematic model (section IV, its MATLAB simulation) as a backend.

Eq. (3) integrated with the body velocities of eq. (4), in the sign convention of
docs/paper.md, kinematic models (body x forward, y left, y_ICRl > 0 > y_ICRr):

    r = (V_r - V_l) / (y_ICRl - y_ICRr)
    u = (V_r y_ICRl - V_l y_ICRr) / (y_ICRl - y_ICRr)
    v = -x_ICRv r

with the ICRs of eq. (17): y_ICRl = d/2, y_ICRr = -d/2 and x_ICRv drawn uniformly in
[-d/2, d/2] from the backend's random stream, unless the level fixes them. The wheel
loop is the same first-order lag as the physics backend's. Walls and stones are not
modelled: the kinematic robot passes through them, as in the paper's simulation.
"""

from __future__ import annotations

import math

import numpy as np

from sandbox.backends import RobotState
from sandbox.sim.drive import lag_factor
from sandbox.world.level import Level
from sandbox.world.types import Pose, Twist, WheelSpeeds


class KinematicBackend:
    """Eq. (3) + eq. (4) + eq. (17), integrated exactly over each physics step."""

    def __init__(self, level: Level, rng: np.random.Generator) -> None:
        spec = level.robot
        half = spec.half_gauge_m
        kin = level.kinematic
        self.y_icr_left = kin.y_icr_left_m if kin.y_icr_left_m is not None else half
        self.y_icr_right = kin.y_icr_right_m if kin.y_icr_right_m is not None else -half
        self.x_icr_v = (
            kin.x_icr_v_m if kin.x_icr_v_m is not None else float(rng.uniform(-half, half))
        )
        self._rocks = [Pose(st.x_m, st.y_m, 0.0) for st in level.stones if st.kind == "rock"]
        self.dt = 1.0 / level.timing.physics_hz
        self._radius = spec.wheel_radius_m
        self._lag = lag_factor(self.dt, spec.wheel_time_constant_s)
        self.reset(Pose(*level.start_pose_rad))

    @property
    def physics_steps(self) -> int:
        """Physics steps since the last reset."""
        return self._steps

    @property
    def contacts(self) -> int:
        """Always 0: the kinematic model has no collisions."""
        return 0

    def reset(self, pose: Pose) -> None:
        """Place the robot at rest at ``pose``."""
        self._x, self._y, self._theta = pose.x, pose.y, pose.theta
        self._wl = self._wr = 0.0
        self._steps = 0
        self._twist = Twist(0.0, 0.0, 0.0)

    def body_twist(self, wheel_left: float, wheel_right: float) -> Twist:
        """Eq. (4) in the convention of docs/paper.md: (u, v, r) from wheel speeds [rad/s]."""
        vl, vr = self._radius * wheel_left, self._radius * wheel_right
        span = self.y_icr_left - self.y_icr_right
        r = (vr - vl) / span
        u = (vr * self.y_icr_left - vl * self.y_icr_right) / span
        return Twist(u, -self.x_icr_v * r, r)

    def advance(self, command: WheelSpeeds, steps: int) -> None:
        """Hold ``command`` [rad/s] for ``steps`` steps of the wheel lag and eq. (3)."""
        dt, lag = self.dt, self._lag
        for _ in range(steps):
            self._wl += lag * (command.left - self._wl)
            self._wr += lag * (command.right - self._wr)
            twist = self.body_twist(self._wl, self._wr)
            # Exact integral of eq. (3) for a twist held constant over dt.
            dtheta = twist.r * dt
            if abs(dtheta) < 1e-9:
                fx, fy = twist.u * dt, twist.v * dt
            else:
                s, c1 = math.sin(dtheta) / twist.r, (1.0 - math.cos(dtheta)) / twist.r
                fx = s * twist.u - c1 * twist.v
                fy = c1 * twist.u + s * twist.v
            c, sn = math.cos(self._theta), math.sin(self._theta)
            self._x += c * fx - sn * fy
            self._y += sn * fx + c * fy
            self._theta += dtheta
            self._twist = twist
        self._steps += steps

    def state(self) -> RobotState:
        """The current state."""
        return RobotState(
            t=self._steps * self.dt,
            pose=Pose(self._x, self._y, self._theta),
            twist=self._twist,
            wheels=WheelSpeeds(self._wl, self._wr),
        )

    def rock_poses(self) -> list[Pose]:
        """The rocks never move here."""
        return list(self._rocks)
