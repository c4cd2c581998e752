"""Wheel drive: the paper's twist-to-wheel mapping (eq. 18-19) and the wheel speed loop.

Section IV of the paper: the controller's (u, v, r) become wheel angular speeds through
eq. (18)-(19); these are scaled to the wheels' saturation and passed through a
first-order transfer function that stands for the wheel speed loops. The physics backend
uses that lag as the reference of each track's motor speed loop, whose voltage saturates
at the battery (``sandbox.backends.physics.motors``, ``docs/physics.md``, "Motors").
"""

from __future__ import annotations

import math

from sandbox.world.robot import RobotSpec
from sandbox.world.types import TwistCommand, WheelMapping, WheelSpeeds

_SIGNED = WheelMapping.SIGNED  # an enum member's lookup on its class is not free


def twist_to_wheels(command: TwistCommand, spec: RobotSpec) -> WheelSpeeds:
    """Map a body twist to wheel speeds, eq. (18)-(19), then scale to saturation.

    U = sqrt(u^2 + v^2) (eq. 18; with ``WheelMapping.SIGNED`` it takes the sign of u),
    W_R = (2U + d r) / (2R), W_L = (2U - d r) / (2R) (eq. 19). When the faster wheel
    exceeds W_max both are scaled by the same factor, which keeps the curvature r / U
    (docs/paper.md, wheel mapping).

    >>> from sandbox.world.robot import RP6
    >>> w = twist_to_wheels(TwistCommand(0.1, 0.0, 0.0), RP6)
    >>> round(w.left, 6), round(w.right, 6)
    (4.0, 4.0)
    """
    speed = math.hypot(command.u, command.v)
    if command.mapping is _SIGNED and command.u < 0.0:
        speed = -speed
    d, radius = spec.track_gauge_m, spec.wheel_radius_m
    right = (2.0 * speed + d * command.r) / (2.0 * radius)
    left = (2.0 * speed - d * command.r) / (2.0 * radius)
    return saturate(WheelSpeeds(left, right), spec.max_wheel_speed_radps)


def saturate(wheels: WheelSpeeds, max_speed: float) -> WheelSpeeds:
    """Scale both wheel speeds by one factor so that neither exceeds ``max_speed`` [rad/s].

    Non-finite inputs are passed through unchanged; the caller rejects them.

    >>> saturate(WheelSpeeds(5.0, 20.0), 10.0)
    WheelSpeeds(left=2.5, right=10.0)
    """
    peak = max(abs(wheels.left), abs(wheels.right))
    if peak <= max_speed or not math.isfinite(peak):
        return wheels
    scale = max_speed / peak
    return WheelSpeeds(wheels.left * scale, wheels.right * scale)


def lag_factor(dt: float, time_constant: float) -> float:
    """Per-step gain of the discretised first-order lag W += a (W_cmd - W).

    a = 1 - exp(-dt / tau), the exact zero-order-hold discretisation; a = 1 when tau = 0.

    >>> round(lag_factor(0.002, 0.08), 6)
    0.02469
    """
    if time_constant <= 0.0:
        return 1.0
    return 1.0 - math.exp(-dt / time_constant)
