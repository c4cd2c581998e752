"""Simulation backends: the protocol every backend follows, and the backend registry.

A backend owns the robot's motion. The runner gives it wheel speed commands (already
saturated) and asks it to advance a number of fixed physics steps; the wheel speed loop
(first-order lag, paper section IV) runs inside the backend at the physics rate.

- ``physics``: a pymunk rigid body whose track contacts produce slip forces
  (``sandbox.backends.physics``).
- ``kinematic``: the paper's MATLAB model, eq. (3) with (u, v, r) from eq. (4) and the
  ICRs of eq. (17) (``sandbox.backends.kinematic``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol

import numpy as np

from sandbox.world.level import Level
from sandbox.world.registry import Registry
from sandbox.world.types import Pose, Twist, WheelSpeeds


class RobotState(NamedTuple):
    """The true state of the robot.

    Attributes:
        t: simulation time [s].
        pose: true pose of the geometric centre (heading unwrapped).
        twist: true body-frame velocity of the geometric centre (u, v, r).
        wheels: actual wheel angular speeds after the wheel loop [rad/s].
    """

    t: float
    pose: Pose
    twist: Twist
    wheels: WheelSpeeds


class Backend(Protocol):
    """What the runner needs from a simulation backend."""

    @property
    def physics_steps(self) -> int:
        """Physics steps taken since the last reset."""
        ...

    @property
    def contacts(self) -> int:
        """Physics steps since the last reset during which the robot touched a wall or rock."""
        ...

    def reset(self, pose: Pose) -> None:
        """Place the robot at rest at ``pose``, wheels stopped, time zero."""
        ...

    def advance(self, command: WheelSpeeds, steps: int) -> None:
        """Hold the wheel speed command [rad/s] for ``steps`` physics steps."""
        ...

    def state(self) -> RobotState:
        """The current true state."""
        ...

    def rock_poses(self) -> list[Pose]:
        """Current poses of the level's rocks, in the order of the level's stone list."""
        ...


BackendFactory = Callable[[Level, np.random.Generator], Backend]
"""Builds a backend for a level; the generator is the backend's own random stream."""

BACKENDS: Registry[BackendFactory] = Registry("backend")
BACKENDS.add(
    "physics",
    "sandbox.backends.physics:PhysicsBackend",
    "pymunk rigid body; track friction from longitudinal and lateral slip forces",
)
BACKENDS.add(
    "kinematic",
    "sandbox.backends.kinematic:KinematicBackend",
    "the paper's kinematic model: eq. (3) with eq. (4) and the ICRs of eq. (17)",
)


def make_backend(name: str, level: Level, rng: np.random.Generator) -> Backend:
    """Build the backend registered as ``name`` for ``level``."""
    return BACKENDS.get(name)(level, rng)
