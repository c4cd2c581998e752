"""ICR-adaptive sliding mode: ``icr-smc`` with the ICRs estimated online by an EKF.

Source: J. Pentzer, S. Brennan, K. Reichard, "Model-based prediction of skid-steer robot
kinematics using online estimation of track instantaneous centers of rotation",
J. Field Robotics 31(3), 2014.

A skid-steer robot's ICRs (y_ICRl, y_ICRr, x_ICRv) depend on the ground: on carpet the
tracks grip sideways and the effective gauge widens, on tile or ice it narrows. Pentzer
et al. estimate them with an extended Kalman filter whose state holds the pose and the
three ICR coordinates, the latter as random walks::

    s = (x, y, theta, y_l, y_r, x_v),   y_l' = w_l,  y_r' = w_r,  x_v' = w_v (white noise)

Prediction (their eq. 3-4, in this project's frame: x forward, y left) with the measured
belt speeds V = R W, held over the control period h (the mean of the last two wheel
readings)::

    r = (V_r - V_l) / (y_l - y_r),   u = (V_r y_l - V_l y_r) / (y_l - y_r),   v = -x_v r
    x+ = x + h (u cos theta - v sin theta),   y+ = y + h (u sin theta + v cos theta),
    theta+ = theta + h r

with the Jacobian F = d s+ / d s (written out in :func:`predict`) and the process noise
Q = diag((h q_v)^2, (h q_v)^2, (h q_r)^2, h q_icr^2, h q_icr^2, h q_icr^2). Update with the
measured pose z = (x, y, theta) (H = [I 0], noise R = diag(s_p^2, s_p^2, s_th^2)), the
heading innovation wrapped to [-pi, pi). Two gates:

- The ICRs are observable only while the robot turns (on a straight run u = V whatever
  they are), so while |r| < r_gate the gain rows of the three ICR states are zeroed and
  only the pose is corrected (Joseph form, so P stays the covariance of that gain).
- The ICR estimates stay within +-icr_band_m of their initial values: pushing a rock
  or a wall also makes the pose lag the prediction, and without a bound the filter
  explains it by ever smaller ICRs (a change of ground moves them by about 10 %).
- An update whose innovation has a Mahalanobis distance nu' S^-1 nu above the 99 %
  chi-square quantile of 3 degrees of freedom (11.34) is rejected (a vision outlier).

The estimates feed :class:`~controllers.icr.IcrSmc`'s law at every step (its unicycle
point x_ICRv and its ICR wheel mapping); they start from the ICRs identified on the
robot's own spec (the start terrain) at the reference's speed and turn rate, or from the
ones given. Estimates and variances are the
controller's log columns (``log.csv``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from controllers.icr import IcrSmc
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, WheelSpeeds, wrap_angle

Array = NDArray[np.float64]

CHI2_3DOF_99 = 11.34
"""99 % quantile of the chi-square distribution with 3 degrees of freedom [-]."""

LOG_COLUMNS: tuple[tuple[str, str], ...] = (
    ("icr_y_left", "estimated y_ICRl [m]"),
    ("icr_y_right", "estimated y_ICRr [m]"),
    ("icr_x_v", "estimated x_ICRv [m]"),
    ("icr_y_left_var", "variance of the y_ICRl estimate [m^2]"),
    ("icr_y_right_var", "variance of the y_ICRr estimate [m^2]"),
    ("icr_x_v_var", "variance of the x_ICRv estimate [m^2]"),
)
"""The controller's extra log columns."""


def predict(s: Array, v_left: float, v_right: float, h: float) -> tuple[Array, Array]:
    """The EKF prediction eq. (3)-(4) over ``h`` [s] and its Jacobian F (6 x 6).

    Args:
        s: the state (x, y, theta, y_l, y_r, x_v) [m, m, rad, m, m, m].
        v_left: left belt speed R W_l [m/s].
        v_right: right belt speed R W_r [m/s].
        h: time step [s].
    """
    x, y, th, yl, yr, xv = s
    gauge = yl - yr
    r = (v_right - v_left) / gauge
    u = (v_right * yl - v_left * yr) / gauge
    v = -xv * r
    c, si = math.cos(th), math.sin(th)
    out = np.array([x + h * (u * c - v * si), y + h * (u * si + v * c), th + h * r, yl, yr, xv])
    dr = np.array([-r / gauge, r / gauge, 0.0])  # d r / d (y_l, y_r, x_v)
    du = np.array([(v_right - u) / gauge, (u - v_left) / gauge, 0.0])
    dv = np.array([-xv * dr[0], -xv * dr[1], -r])
    jac = np.eye(6)
    jac[0, 2] = h * (-u * si - v * c)
    jac[1, 2] = h * (u * c - v * si)
    jac[0, 3:] = h * (c * du - si * dv)
    jac[1, 3:] = h * (si * du + c * dv)
    jac[2, 3:] = h * dr
    return out, jac


class IcrAdaptive(IcrSmc):
    """``icr-smc`` whose ICRs are estimated online (Pentzer et al. 2014's EKF)."""

    log_columns = LOG_COLUMNS

    class Params(IcrSmc.Params):
        """The gains of ``icr-smc`` plus the filter's noise levels and gates."""

        pose_std_m: float = Field(
            0.001, gt=0, le=1.0, description="Position measurement noise s_p [m]."
        )
        heading_std_rad: float = Field(
            0.01, gt=0, le=1.0, description="Heading measurement noise s_th [rad]."
        )
        speed_noise_mps: float = Field(
            0.005, gt=0, le=1.0, description="Model error of the body speed q_v [m/s]."
        )
        yaw_noise_radps: float = Field(
            0.01, gt=0, le=10.0, description="Model error of the yaw rate q_r [rad/s]."
        )
        icr_walk: float = Field(
            0.01,
            ge=0,
            le=1.0,
            description=(
                "Random walk q_icr of the ICRs [m/sqrt(s)]: fast enough to converge within a "
                "5 s stay on a new floor; through a webcam, whose errors drift with the "
                "position, 0.003 gives steadier estimates."
            ),
        )
        icr_initial_std_m: float = Field(
            0.01, gt=0, le=1.0, description="Initial standard deviation of the ICRs [m]."
        )
        yaw_gate_radps: float = Field(
            0.05, ge=0, le=10.0, description="|r| below which the ICRs are not updated [rad/s]."
        )
        icr_band_m: float = Field(
            0.015,
            gt=0,
            le=1.0,
            description="Largest move of each ICR estimate from its initial value [m].",
        )
        outlier_gate: bool = Field(
            True, description="Reject updates beyond the 99 % chi-square distance."
        )

    def __init__(self, params: IcrAdaptive.Params | None = None) -> None:
        self.params: IcrAdaptive.Params = params or IcrAdaptive.Params()
        super().__init__(self.params)
        self._s = np.zeros(6)
        self._p = np.eye(6)
        self._wheels: WheelSpeeds | None = None
        self._started = False
        self._d = 0.095
        self._icr0 = np.zeros(3)

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Forget the filter; it starts at the first step, from the initial ICRs."""
        super().reset(spec, rng)
        p = self.params
        self._d = spec.track_gauge_m
        self._s = np.zeros(6)
        self._p = np.diag([1.0, 1.0, 1.0, *([p.icr_initial_std_m**2] * 3)])
        self._wheels = None
        self._started = False

    @property
    def estimate(self) -> tuple[float, float, float]:
        """The current (y_ICRl, y_ICRr, x_ICRv) estimate [m]."""
        return float(self._s[3]), float(self._s[4]), float(self._s[5])

    @property
    def variances(self) -> tuple[float, float, float]:
        """The variances of the ICR estimates [m^2]."""
        return float(self._p[3, 3]), float(self._p[4, 4]), float(self._p[5, 5])

    def log_values(self) -> tuple[float, ...]:
        """The values of ``log_columns`` after the last control step."""
        return (*self.estimate, *self.variances)

    def _filter(self, obs: Observation) -> None:
        p = self.params
        z = np.array(obs.pose, dtype=np.float64)
        if not self._started:  # the first measurement sets the pose; the ICRs start from
            self._s[:3] = z  # the parameters, else from those identified at the regime
            self._icr0 = np.array(self._find_icr(obs))
            self._s[3:] = self._icr0
            self._p[:3, :3] = np.diag([p.pose_std_m**2, p.pose_std_m**2, p.heading_std_rad**2])
            self._started = True
            self._wheels = obs.wheel_speeds
            return
        h = obs.dt
        last = self._wheels if self._wheels is not None else obs.wheel_speeds
        rad = self._radius
        v_left = 0.5 * rad * (last.left + obs.wheel_speeds.left)
        v_right = 0.5 * rad * (last.right + obs.wheel_speeds.right)
        self._wheels = obs.wheel_speeds
        s, jac = predict(self._s, v_left, v_right, h)
        walk = h * p.icr_walk**2
        q = np.diag(
            [
                (h * p.speed_noise_mps) ** 2,
                (h * p.speed_noise_mps) ** 2,
                (h * p.yaw_noise_radps) ** 2,
                walk,
                walk,
                walk,
            ]
        )
        cov = jac @ self._p @ jac.T + q
        if obs.pose_fresh:
            nu = z - s[:3]
            nu[2] = wrap_angle(float(nu[2]))
            meas = np.diag([p.pose_std_m**2, p.pose_std_m**2, p.heading_std_rad**2])
            innov = cov[:3, :3] + meas
            if not p.outlier_gate or float(nu @ np.linalg.solve(innov, nu)) <= CHI2_3DOF_99:
                gain = np.linalg.solve(innov, cov[:3, :]).T  # P H' S^-1 (S symmetric)
                yaw = (v_right - v_left) / (s[3] - s[4])
                if abs(yaw) < p.yaw_gate_radps:
                    gain[3:, :] = 0.0
                s = s + gain @ nu
                ikh = np.eye(6)
                ikh[:, :3] -= gain
                cov = ikh @ cov @ ikh.T + gain @ meas @ gain.T
        self._s, self._p = s, 0.5 * (cov + cov.T)
        # Keep the estimates within the band about their initial values (a push against a
        # rock is no change of ground, but the filter would read it as one), and the track
        # ICRs on their own sides of the body.
        band = p.icr_band_m
        lo, hi = self._icr0 - band, self._icr0 + band
        self._s[3:] = np.minimum(np.maximum(self._s[3:], lo), hi)
        self._s[3] = max(self._s[3], 0.25 * self._d)
        self._s[4] = min(self._s[4], -0.25 * self._d)

    def control(self, obs: Observation) -> WheelSpeeds:
        """Update the ICR estimate, then apply the ``icr-smc`` law with it."""
        self._filter(obs)
        self._icr = self.estimate
        return super().control(obs)
