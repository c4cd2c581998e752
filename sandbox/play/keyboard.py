"""Driving by keyboard: which drive keys are held, and the wheel speeds they ask for.

The keys drive the tracks directly, as a tank: forward/back turn both tracks the same
way, left/right turn them against each other (left: the left track back, the right one
forward, so the robot turns counter-clockwise and its heading grows). Together they make
an arc. Magnitudes are fractions of the robot's wheel saturation W_max; boost (Shift)
raises the forward/back fraction to W_max. The result is saturated like any command
(both wheels scaled by one factor, which keeps the curvature).

No pygame here: the window maps its key codes to :class:`DriveKeys`.
"""

from __future__ import annotations

from dataclasses import dataclass

from sandbox.sim.drive import saturate
from sandbox.world.types import WheelSpeeds

DRIVE_FRACTION = 0.6
"""Forward/back wheel speed as a fraction of W_max [-]."""

BOOST_FRACTION = 1.0
"""Forward/back wheel speed with boost held, as a fraction of W_max [-]."""

TURN_FRACTION = 0.4
"""Turning differential (added to the right wheel, taken from the left) per W_max [-]."""


@dataclass(frozen=True, slots=True)
class DriveKeys:
    """The drive keys held now."""

    forward: bool = False
    back: bool = False
    left: bool = False
    right: bool = False
    boost: bool = False

    @property
    def driving(self) -> bool:
        """Whether a key that moves the robot is held (boost alone does not)."""
        return self.forward or self.back or self.left or self.right


def manual_command(keys: DriveKeys, max_wheel_speed_radps: float) -> WheelSpeeds:
    """The wheel speeds [rad/s] the held keys ask for.

    Args:
        keys: the drive keys held.
        max_wheel_speed_radps: the robot's wheel saturation W_max [rad/s].

    >>> manual_command(DriveKeys(left=True), 10.0)
    WheelSpeeds(left=-4.0, right=4.0)
    >>> manual_command(DriveKeys(forward=True, left=True), 10.0)
    WheelSpeeds(left=2.0, right=10.0)
    >>> manual_command(DriveKeys(), 10.0)
    WheelSpeeds(left=0.0, right=0.0)
    """
    w_max = max_wheel_speed_radps
    fraction = BOOST_FRACTION if keys.boost else DRIVE_FRACTION
    drive = (float(keys.forward) - float(keys.back)) * fraction * w_max
    turn = (float(keys.left) - float(keys.right)) * TURN_FRACTION * w_max
    return saturate(WheelSpeeds(drive - turn, drive + turn), w_max)
