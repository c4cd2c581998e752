"""LQR on the linearised tracking-error dynamics, gain-scheduled on the reference speed.

Source: the linear-quadratic regulator (R. E. Kalman, "Contributions to the theory of
optimal control", 1960) applied to the unicycle's error dynamics linearised about the
reference, as in the LQR path trackers of PythonRobotics (A. Sakai et al., 2018) and in
G. Klančar, I. Škrjanc, "Tracking-error model-based predictive control for mobile
robots", Robotics and Autonomous Systems 55, 2007 (the same error model).

Errors of eq. (6), e = R(theta)(eta - eta_d), obey for a unicycle::

    de1 = u - u_d cos e3 + r e2,   de2 = u_d sin e3 - r e1,   de3 = r - r_d

With the inputs mu1 = u - u_d cos e3 and mu2 = r - r_d, linearised about e = 0::

    de/dt = A e + B mu,   A = [[0, r_d, 0], [-r_d, 0, u_d], [0, 0, 0]],   B = [e_1, e_3]

The gains are designed with r_d = 0: the r_d terms only rotate (e1, e2) and leave their
norm unchanged. A is then a function of u_d alone; it is discretised with a zero-order
hold over the control period h (A_h = I + h A, B_h = [[h, 0], [0, h^2 u_d / 2], [0, h]])
and the discrete algebraic Riccati equation gives K(u_d) = (R + B_h' P B_h)^-1 B_h' P A_h
for min sum e' Q e + mu' R mu. K is tabulated on a grid of u_d at reset and interpolated
linearly (the gain schedule); the law is::

    mu = -K(u_d) (e1, e2, wrap(e3)),   u = u_d cos e3 + mu1,   r = r_d + mu2

Q and R follow Bryson's rule: Q = diag(1 / e_max^2), R = diag(1 / mu_max^2).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from pydantic import Field
from scipy.linalg import solve_discrete_are  # type: ignore[import-untyped, unused-ignore]

from controllers import base
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, TrackingError, TwistCommand, wrap_angle

SCHEDULE_POINTS = 24
"""Grid points of the gain schedule over u_d [-]."""


def discrete_error_model(u_d: float, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(A_h, B_h): the linearised error dynamics at r_d = 0 held over ``dt`` [s] (exact)."""
    a = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, dt * u_d], [0.0, 0.0, 1.0]])
    b = np.array([[dt, 0.0], [0.0, 0.5 * dt * dt * u_d], [0.0, dt]])
    return a, b


def lqr_gain(
    u_d: float, dt: float, q: NDArray[np.float64], r: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The discrete LQR gain K (2 x 3) of the error model at reference speed ``u_d``."""
    a, b = discrete_error_model(u_d, dt)
    p = solve_discrete_are(a, b, q, r)
    gain: NDArray[np.float64] = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    return gain


class Lqr:
    """Discrete LQR on the linearised error dynamics, K scheduled on u_d."""

    class Params(base.Params):
        """Bryson's-rule weights and the schedule's speed range."""

        e1_max_m: float = Field(0.1, gt=0, le=10.0, description="Acceptable along-track error [m].")
        e2_max_m: float = Field(
            0.05, gt=0, le=10.0, description="Acceptable cross-track error [m]."
        )
        e3_max_rad: float = Field(
            0.3, gt=0, le=math.pi, description="Acceptable heading error [rad]."
        )
        surge_max_mps: float = Field(
            0.1, gt=0, le=5.0, description="Acceptable surge correction mu1 [m/s]."
        )
        yaw_max_radps: float = Field(
            1.0, gt=0, le=50.0, description="Acceptable yaw-rate correction mu2 [rad/s]."
        )
        min_speed_mps: float = Field(
            0.02,
            gt=0,
            le=1.0,
            description="Lowest u_d of the schedule (e2 is uncontrollable at u_d = 0) [m/s].",
        )

    def __init__(self, params: Lqr.Params | None = None) -> None:
        self.params = params or Lqr.Params()
        self._speeds = np.zeros(0)
        self._gains = np.zeros((0, 2, 3))
        self._dt = 0.0
        self._u_top = 0.25

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Forget the schedule; it is built at the first control step (which knows h)."""
        self._u_top = max(spec.max_track_speed_mps, 2.0 * self.params.min_speed_mps)
        self._dt = 0.0

    def _schedule(self, dt: float) -> None:
        p = self.params
        q = np.diag([p.e1_max_m**-2, p.e2_max_m**-2, p.e3_max_rad**-2])
        r = np.diag([p.surge_max_mps**-2, p.yaw_max_radps**-2])
        self._speeds = np.linspace(p.min_speed_mps, self._u_top, SCHEDULE_POINTS)
        self._gains = np.stack([lqr_gain(float(v), dt, q, r) for v in self._speeds])
        self._dt = dt

    def gain(self, u_d: float) -> NDArray[np.float64]:
        """K(u_d), interpolated linearly in the schedule (clamped at its ends)."""
        speeds = self._speeds
        v = min(max(u_d, float(speeds[0])), float(speeds[-1]))
        i = min(int(np.searchsorted(speeds, v, side="right")) - 1, len(speeds) - 2)
        w = (v - speeds[i]) / (speeds[i + 1] - speeds[i])
        out: NDArray[np.float64] = (1.0 - w) * self._gains[i] + w * self._gains[i + 1]
        return out

    def control(self, obs: Observation) -> TwistCommand:
        """The law mu = -K(u_d) e on the eq. (6) errors."""
        if obs.dt != self._dt:
            self._schedule(obs.dt)
        ref = obs.reference
        err = TrackingError.between(obs.pose, ref.pose)
        e3 = wrap_angle(err.e3)
        k = self.gain(ref.u_d)
        mu1 = -(k[0, 0] * err.e1 + k[0, 1] * err.e2 + k[0, 2] * e3)
        mu2 = -(k[1, 0] * err.e1 + k[1, 1] * err.e2 + k[1, 2] * e3)
        return TwistCommand(ref.u_d * math.cos(e3) + mu1, 0.0, ref.r_d + mu2)
