"""Frozen value types shared by the simulation, the controllers and the runner.

Frames (docs/paper.md, kinematic models, the paper's Fig. 1): the world frame has x to the right and
y up (arena metres, origin in the arena's lower-left corner); the body frame has x
forward and y to the left; headings are counter-clockwise from the world x axis and are
*unwrapped* (they run over (-inf, inf), as the paper's heading sub-routine does).

The value types are typed ``NamedTuple``s rather than frozen dataclasses: just as
immutable, but a control step builds about a dozen of them, and a ``NamedTuple`` is built
three to seven times faster (a 12-field ``ReferenceSample``: 0.4 us against 2.4 us), which
the speed goal of a headless run needs.
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import NamedTuple


class Pose(NamedTuple):
    """A planar pose in the world frame.

    Attributes:
        x: position along the world x axis [m].
        y: position along the world y axis [m].
        theta: heading, counter-clockwise from world x, unwrapped [rad].
    """

    x: float
    y: float
    theta: float


class Twist(NamedTuple):
    """A body-frame velocity: surge u, sway v, yaw rate r (the paper's eq. 3).

    Attributes:
        u: surge, forward velocity [m/s].
        v: sway, leftward velocity [m/s].
        r: yaw rate, counter-clockwise [rad/s].
    """

    u: float
    v: float
    r: float


class WheelSpeeds(NamedTuple):
    """Angular speeds of the two driving wheels (sprockets) [rad/s], positive forward."""

    left: float
    right: float


class WheelMapping(StrEnum):
    """How a body twist (u, v, r) becomes wheel speeds (eq. 18-19; docs/paper.md, wheel mapping).

    ``PAPER`` is eq. (18) as printed, U = sqrt(u^2 + v^2): never negative, so it cannot
    drive backwards. ``SIGNED`` is U = sign(u) sqrt(u^2 + v^2), the sign-preserving
    variant; with v = 0 it is U = u, the paper's first-strategy mapping.
    """

    PAPER = "paper"
    SIGNED = "signed"


class TwistCommand(NamedTuple):
    """A controller's command as a body twist, mapped to wheels by eq. (18)-(19).

    Attributes:
        u: commanded surge [m/s].
        v: commanded sway [m/s] (a skid-steer robot cannot choose it; eq. 18 folds it
            into the forward speed).
        r: commanded yaw rate [rad/s].
        mapping: which form of eq. (18) to use.
    """

    u: float
    v: float
    r: float
    mapping: WheelMapping = WheelMapping.SIGNED


Command = TwistCommand | WheelSpeeds
"""What a controller returns: a body twist to map, or wheel angular speeds directly."""


class ReferenceSample(NamedTuple):
    """The reference trajectory at one instant, with the derivatives controllers need.

    The reference heading is the tangent direction, so the reference moves as a unicycle
    and its body-frame sway ``v_d`` is zero for the shipped trajectories; the field is
    kept so that a reference with sway can be expressed.

    Attributes:
        t: time [s].
        x, y: reference position [m].
        theta: reference heading, unwrapped [rad].
        dx, dy: first time derivatives of x_d, y_d [m/s].
        ddx, ddy: second time derivatives of x_d, y_d [m/s^2].
        u_d: reference surge, eq. (10): sqrt(dx^2 + dy^2) [m/s].
        v_d: reference sway in its own body frame [m/s].
        r_d: reference yaw rate, eq. (11): (ddy dx - ddx dy) / (dx^2 + dy^2) [rad/s].
        du_d: time derivative of u_d, (dx ddx + dy ddy) / u_d [m/s^2].
    """

    t: float
    x: float
    y: float
    theta: float
    dx: float
    dy: float
    ddx: float
    ddy: float
    u_d: float
    v_d: float
    r_d: float
    du_d: float

    @property
    def pose(self) -> Pose:
        """The reference pose."""
        return Pose(self.x, self.y, self.theta)


class Observation(NamedTuple):
    """What a controller receives at every control step.

    Attributes:
        t: simulation time [s].
        dt: control period [s].
        pose: the *estimated* pose (the true pose with the ``truth`` sensor).
        reference: the reference sample at time ``t``.
        wheel_speeds: the measured wheel angular speeds [rad/s].
        pose_fresh: False when the sensor had no new measurement this step and ``pose``
            is held from an earlier one.
    """

    t: float
    dt: float
    pose: Pose
    reference: ReferenceSample
    wheel_speeds: WheelSpeeds
    pose_fresh: bool = True


class TrackingError(NamedTuple):
    """The tracking error in the robot's frame, eq. (5)-(6): e = R(theta)(eta - eta_d).

    Attributes:
        e1: along-track error [m] (positive: the robot is ahead).
        e2: cross-track error [m] (positive: the robot is left of the reference).
        e3: heading error theta - theta_d [rad], not wrapped.
    """

    e1: float
    e2: float
    e3: float

    @classmethod
    def between(
        cls, pose: Pose, ref: Pose | ReferenceSample, *, wrap: bool = False
    ) -> TrackingError:
        """Eq. (6): the error of ``pose`` relative to ``ref``, in the robot's frame.

        ``ref`` is a pose or a reference sample (its x, y and theta). With ``wrap`` the
        heading error e3 is wrapped to [-pi, pi) (:func:`wrap_angle`).

        >>> TrackingError.between(Pose(1.0, 2.0, 0.0), Pose(0.0, 2.0, 0.0)).e1
        1.0
        >>> TrackingError.between(Pose(0.0, 0.0, 4.0), Pose(0.0, 0.0, 0.0), wrap=True).e3
        -2.2831853071795862
        """
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = pose.x - ref.x, pose.y - ref.y
        e3 = pose.theta - ref.theta
        return cls(dx * c + dy * s, -dx * s + dy * c, wrap_angle(e3) if wrap else e3)


def wrap_angle(angle: float) -> float:
    """Wrap an angle to [-pi, pi) [rad].

    >>> round(wrap_angle(3 * math.pi / 2), 6)
    -1.570796
    """
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
