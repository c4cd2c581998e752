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
        valid: the last measurement passed the sensor's own checks (a plate found but
            misshapen, cut, or turned by an implausible jump is detected but not valid).
        quality: the sensor's confidence in the last measurement [0-1].
        std: standard deviations of the estimate (x [m], y [m], theta [rad]); zeros
            when the sensor keeps no covariance.
        innovation: the last measurement minus the prediction (x [m], y [m], theta
            [rad]) of a filtering sensor at this step; zeros otherwise.
        nis: the innovation's squared Mahalanobis distance [-] (0: none this step).
        accepted: a measurement was fused into the estimate at this step.
    """

    pose: Pose
    fresh: bool = True
    detected: bool = True
    valid: bool = True
    quality: float = 1.0
    std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    innovation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    nis: float = 0.0
    accepted: bool = True


class PoseSensor(Protocol):
    """What the simulation needs from a pose sensor.

    A sensor that never looks at the rocks may set a class attribute ``sees_rocks =
    False``: the simulation then passes an empty ``rocks`` list instead of reading the
    rocks' poses from the backend at every control step.
    """

    def reset(self, pose: Pose) -> None:
        """Start a run with the robot at ``pose``."""
        ...

    def measure(self, state: RobotState, rocks: list[Pose]) -> SensorReading:
        """The estimate available to the controller at ``state.t``."""
        ...


class TruthSensor:
    """The true pose, every control step."""

    sees_rocks = False
    """The true pose does not depend on the rocks: the simulation passes none."""

    def reset(self, pose: Pose) -> None:
        """Nothing to reset."""

    def measure(self, state: RobotState, rocks: list[Pose]) -> SensorReading:
        """The true pose."""
        return SensorReading(state.pose)
