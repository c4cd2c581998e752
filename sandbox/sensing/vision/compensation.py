"""Latency compensation without a filter: predict a delayed measurement to the present.

A :class:`LatencyCompensator` gets each released measurement with the instant it refers
to and predicts the pose at the current time. :class:`ConstantVelocityCompensator` (used
when ``CameraSpec.latency_compensation`` is set) extrapolates the motion between the last
two measurements; the pose filter (``estimator``) is the better answer.
"""

from __future__ import annotations

from typing import Protocol

from sandbox.world.types import Pose

_EPS_S = 1e-9


class LatencyCompensator(Protocol):
    """Predicts the pose at the current time from delayed measurements."""

    def reset(self, pose: Pose) -> None:
        """Start a run at ``pose``."""
        ...

    def update(self, t_capture: float, pose: Pose) -> None:
        """A measurement of the pose at ``t_capture`` [s] has arrived."""
        ...

    def predict(self, t: float, held: Pose) -> Pose:
        """The estimate for time ``t`` [s]; ``held`` is the last measurement."""
        ...


class ConstantVelocityCompensator:
    """Extrapolate the last two measurements at constant world velocity.

    Args:
        max_horizon_s: never extrapolate further than this past the last capture [s]
            (when detection is lost the estimate then stops).
    """

    def __init__(self, max_horizon_s: float = 0.3) -> None:
        self.max_horizon_s = max_horizon_s
        self._last: tuple[float, Pose] | None = None
        self._rate = (0.0, 0.0, 0.0)

    def reset(self, pose: Pose) -> None:
        """Forget the motion."""
        self._last = None
        self._rate = (0.0, 0.0, 0.0)

    def update(self, t_capture: float, pose: Pose) -> None:
        """Update the velocity from the previous measurement."""
        if self._last is not None and t_capture > self._last[0] + _EPS_S:
            t0, p0 = self._last
            dt = t_capture - t0
            self._rate = ((pose.x - p0.x) / dt, (pose.y - p0.y) / dt, (pose.theta - p0.theta) / dt)
        self._last = (t_capture, pose)

    def predict(self, t: float, held: Pose) -> Pose:
        """``held`` moved on by the velocity for the time since its capture."""
        if self._last is None:
            return held
        dt = min(max(t - self._last[0], 0.0), self.max_horizon_s)
        vx, vy, vr = self._rate
        return Pose(held.x + vx * dt, held.y + vy * dt, held.theta + vr * dt)
