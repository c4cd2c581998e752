"""An extended Kalman filter: wheel odometry through the ICR model, corrected by the camera.

State s = (x, y, theta, b) [m, m, rad, rad/s], covariance P: the pose and a yaw-rate bias b
(the ICR model is identified at a few wheel-speed pairs; at other speeds the tracks slip
a little more or less, which turns the predicted heading away at a steady rate).

**Prediction** at the control rate with the measured wheel speeds w_l, w_r [rad/s] (the
belts move at V = w r_w), through the ICR kinematics of the paper's eq. (3)-(4) with the
identified ICRs (``sandbox.tools.identify``):

    r = (V_r - V_l) / (y_ICRl - y_ICRr)
    u = (V_r y_ICRl - V_l y_ICRr) / (y_ICRl - y_ICRr),   v = -x_ICRv r

    x+ = x + (u cos(theta) - v sin(theta)) dt,  y+ = y + (u sin(theta) + v cos(theta)) dt,
    theta+ = theta + (r + b) dt,  b+ = b   (integrated along the exact arc)

    F = I + [[0, 0, a_x, a_x dt / 2], [0, 0, a_y, a_y dt / 2], [0, 0, 0, dt], [0, 0, 0, 0]]
    a_x = -(u sin(theta) + v cos(theta)) dt,  a_y = (u cos(theta) - v sin(theta)) dt
    P+ = F P F^T + diag(s_u^2 dt^2, s_u^2 dt^2, s_r^2 dt^2, s_b^2 dt)

(a velocity error held over the step, isotropic in the plane; the bias a random walk of
``bias_walk`` rad/s per root second), with
s_u = speed_noise |u| + speed_noise_floor and s_r = yaw_noise |r| + yaw_noise_floor (slip
that the ICR model does not explain). Over one interval the wheel speeds are the mean of
its ends.

**Update** with a camera pose z = (x, y, theta) of the instant the frame's plate refers
to (mid-exposure, at the plate's rolling-shutter row), H = [I_3 0]:

    y = z - H s (theta wrapped to [-pi, pi)),  S = H P H^T + R,  d^2 = y^T S^-1 y
    K = P H^T S^-1,  s <- s + K y,  P <- (I - K H) P (I - K H)^T + K R K^T  (Joseph form)

The measurement is rejected when d^2 exceeds the gate (chi-square, 3 dof, 99 %: 11.34),
so a heading flipped by pi (d^2 in the thousands) is never fused.

**Latency**: a frame's pose arrives ``latency`` after its instant. The filter keeps a
history of (t, s, P, wheels) at every control step; an update at a past instant t_m rolls
back to the step before t_m, predicts to t_m, updates, and predicts again through the
stored wheel speeds to the present (a delayed measurement update with re-prediction).
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.spec import EkfSpec
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Pose, Twist, WheelSpeeds, wrap_angle

Matrix = NDArray[np.float64]

HISTORY = 128
"""Control steps of history kept for delayed updates."""


def advance_pose(pose: Pose, twist: Twist, dt: float) -> Pose:
    """The pose after ``dt`` [s] (negative: before) at a constant body twist (exact arc)."""
    theta1 = pose.theta + twist.r * dt
    if abs(twist.r * dt) < 1e-9:
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        return Pose(
            pose.x + (twist.u * c - twist.v * s) * dt,
            pose.y + (twist.u * s + twist.v * c) * dt,
            theta1,
        )
    s0, c0 = math.sin(pose.theta), math.cos(pose.theta)
    s1, c1 = math.sin(theta1), math.cos(theta1)
    r = twist.r
    return Pose(
        pose.x + (twist.u * (s1 - s0) + twist.v * (c1 - c0)) / r,
        pose.y + (-twist.u * (c1 - c0) + twist.v * (s1 - s0)) / r,
        theta1,
    )


@functools.lru_cache(maxsize=8)
def identified_icrs(robot: RobotSpec) -> tuple[float, float, float]:
    """(y_ICRl, y_ICRr, x_ICRv) [m] of ``robot``, identified on the physics backend (memoised)."""
    from sandbox.tools.identify import identify_icr
    from sandbox.world.level import default_level

    fit = identify_icr(default_level(robot=robot))
    return fit.y_icr_left_m, fit.y_icr_right_m, fit.x_icr_v_m


@dataclass(frozen=True, slots=True)
class Fusion:
    """What happened to one camera measurement.

    Attributes:
        innovation: y = z - s at the measurement's instant (x [m], y [m], theta [rad]).
        nis: d^2 = y^T S^-1 y [-].
        accepted: whether it was fused (d^2 within the gate).
    """

    innovation: tuple[float, float, float]
    nis: float
    accepted: bool


@dataclass(slots=True)
class _Entry:
    t: float
    s: Matrix
    p: Matrix
    wheels: WheelSpeeds


class PoseEkf:
    """The filter of the module docstring.

    Args:
        robot: the robot (wheel radius; its ICRs when ``spec`` does not give them).
        spec: the filter's parameters.
    """

    def __init__(self, robot: RobotSpec, spec: EkfSpec) -> None:
        self.spec = spec
        self.wheel_radius_m = robot.wheel_radius_m
        given = (spec.y_icr_left_m, spec.y_icr_right_m, spec.x_icr_v_m)
        found = identified_icrs(robot) if None in given else (0.0, 0.0, 0.0)
        self.y_left, self.y_right, self.x_v = (
            float(g) if g is not None else f for g, f in zip(given, found, strict=True)
        )
        self.r = np.diag(
            [spec.position_sigma_m**2, spec.position_sigma_m**2, spec.heading_sigma_rad**2]
        )
        self._history: deque[_Entry] = deque(maxlen=HISTORY)
        self.rejected_in_row = 0

    # ----------------------------------------------------------------- state

    def reset(self, t: float, pose: Pose, wheels: WheelSpeeds | None = None) -> None:
        """Start at ``pose`` at time ``t`` [s] (1 cm, 0.05 rad, a bias of 0.02 rad/s)."""
        self._history.clear()
        p0 = np.diag([1e-4, 1e-4, 0.05**2, 0.02**2])
        w = wheels if wheels is not None else WheelSpeeds(0.0, 0.0)
        self._history.append(_Entry(t, np.array([pose.x, pose.y, pose.theta, 0.0]), p0, w))
        self.rejected_in_row = 0

    @property
    def pose(self) -> Pose:
        """The estimate now."""
        s = self._history[-1].s
        return Pose(float(s[0]), float(s[1]), float(s[2]))

    @property
    def covariance(self) -> Matrix:
        """P now (4, 4)."""
        return self._history[-1].p

    @property
    def yaw_bias_radps(self) -> float:
        """The estimated yaw-rate bias b [rad/s]."""
        return float(self._history[-1].s[3])

    def twist(self, wheels: WheelSpeeds) -> Twist:
        """Body twist (u [m/s], v [m/s], r [rad/s]) of the ICR model, eq. (3)-(4)."""
        vl = wheels.left * self.wheel_radius_m
        vr = wheels.right * self.wheel_radius_m
        span = self.y_left - self.y_right
        r = (vr - vl) / span
        u = (vr * self.y_left - vl * self.y_right) / span
        return Twist(u, -self.x_v * r, r)

    def _predict(
        self, s: Matrix, p: Matrix, wheels: WheelSpeeds, dt: float
    ) -> tuple[Matrix, Matrix]:
        if dt <= 0:
            return s, p
        model = self.twist(wheels)
        bias = float(s[3])
        tw = Twist(model.u, model.v, model.r + bias)
        theta = float(s[2])
        nxt = advance_pose(Pose(float(s[0]), float(s[1]), theta), tw, dt)
        c, sn = math.cos(theta), math.sin(theta)
        f = np.eye(4)
        f[0, 2] = -(tw.u * sn + tw.v * c) * dt
        f[1, 2] = (tw.u * c - tw.v * sn) * dt
        f[0, 3] = 0.5 * f[0, 2] * dt
        f[1, 3] = 0.5 * f[1, 2] * dt
        f[2, 3] = dt
        sp = self.spec
        su = sp.speed_noise * abs(tw.u) + sp.speed_noise_floor_mps
        sr = sp.yaw_noise * abs(model.r) + sp.yaw_noise_floor_radps
        q = np.zeros((4, 4))
        q[0, 0] = q[1, 1] = su * su * dt * dt  # isotropic in the plane: rotation-free
        q[2, 2] = sr * sr * dt * dt
        q[3, 3] = sp.bias_walk * sp.bias_walk * dt
        return np.array([nxt.x, nxt.y, nxt.theta, bias]), f @ p @ f.T + q

    def predict(self, t: float, wheels: WheelSpeeds) -> None:
        """Advance to time ``t`` [s], where the wheels turn at ``wheels`` [rad/s]."""
        last = self._history[-1]
        mean = WheelSpeeds(
            0.5 * (last.wheels.left + wheels.left), 0.5 * (last.wheels.right + wheels.right)
        )
        s, p = self._predict(last.s, last.p, mean, t - last.t)
        self._history.append(_Entry(t, s, p, wheels))

    # ----------------------------------------------------------------- update

    def update(self, t_meas: float, z: Pose) -> Fusion:
        """Fuse a camera pose of the instant ``t_meas`` [s] (at or before now)."""
        hist = self._history
        i = len(hist) - 1
        while i > 0 and hist[i].t > t_meas:
            i -= 1
        base = hist[i]
        if i + 1 < len(hist):
            nxt = hist[i + 1]
            mean = WheelSpeeds(
                0.5 * (base.wheels.left + nxt.wheels.left),
                0.5 * (base.wheels.right + nxt.wheels.right),
            )
        else:
            mean = base.wheels
        dt = max(t_meas - base.t, 0.0) if i + 1 < len(hist) else 0.0
        s, p = self._predict(base.s, base.p, mean, dt)
        y = np.array([z.x - s[0], z.y - s[1], wrap_angle(z.theta - float(s[2]))])
        big_s = p[:3, :3] + self.r
        s_inv = np.linalg.inv(big_s)
        nis = float(y @ s_inv @ y)
        innovation = (float(y[0]), float(y[1]), float(y[2]))
        if nis > self.spec.gate:
            self.rejected_in_row += 1
            if self.rejected_in_row < self.spec.reinit_after:
                return Fusion(innovation, nis, False)
            # Lost: restart from the camera at the measurement's instant.
            s = np.array([z.x, z.y, float(s[2]) + float(y[2]), float(s[3])])
            p = p.copy()
            p[:3, :] = 0.0
            p[:, :3] = 0.0
            p[:3, :3] = self.r * 4.0
        else:
            k = p[:, :3] @ s_inv
            s = s + k @ y
            ik = np.eye(4)
            ik[:, :3] -= k
            p = ik @ p @ ik.T + k @ self.r @ k.T
        self.rejected_in_row = 0
        self._repredict(i, t_meas, s, p, mean)
        return Fusion(innovation, nis, True)

    def _repredict(self, i: int, t_meas: float, s: Matrix, p: Matrix, mean: WheelSpeeds) -> None:
        """Replace the history after entry ``i`` by predictions from (s, p) at ``t_meas``."""
        hist = self._history
        t = t_meas
        if i + 1 >= len(hist):  # the measurement is of now (or later): no re-prediction
            hist[-1] = _Entry(hist[-1].t, s, p, hist[-1].wheels)
            return
        for j in range(i + 1, len(hist)):
            entry = hist[j]
            prev = hist[j - 1]
            w = (
                mean
                if j == i + 1
                else WheelSpeeds(
                    0.5 * (prev.wheels.left + entry.wheels.left),
                    0.5 * (prev.wheels.right + entry.wheels.right),
                )
            )
            s, p = self._predict(s, p, w, entry.t - t)
            hist[j] = _Entry(entry.t, s, p, entry.wheels)
            t = entry.t
