"""Pose sensors: where the controller's pose estimate comes from.

A sensor is called once per control step with the true state and returns a
:class:`SensorReading`. ``truth`` returns the true pose. The vision sensor (an overhead
camera rendered and read back with OpenCV) lives in ``sandbox.sensing.vision``.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

from sandbox.backends import RobotState
from sandbox.world.types import Pose


class SensorReading(NamedTuple):
    """One pose estimate.

    Attributes:
        pose: the estimated pose (held from an earlier measurement when not fresh).
        fresh: a new measurement arrived at this control step.
        detected: the last measurement found the robot (False: the estimate is held
            because the robot was not detected).
    """

    pose: Pose
    fresh: bool = True
    detected: bool = True


class PoseSensor(Protocol):
    """What the simulation needs from a pose sensor."""

    def reset(self, pose: Pose) -> None:
        """Start a run with the robot at ``pose``."""
        ...

    def measure(self, state: RobotState, rocks: list[Pose]) -> SensorReading:
        """The estimate available to the controller at ``state.t``."""
        ...


class TruthSensor:
    """The true pose, every control step."""

    def reset(self, pose: Pose) -> None:
        """Nothing to reset."""

    def measure(self, state: RobotState, rocks: list[Pose]) -> SensorReading:
        """The true pose."""
        return SensorReading(state.pose)
