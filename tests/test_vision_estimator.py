"""The pose EKF: ICR prediction, delayed updates, gating, and the filter in the loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sandbox.sensing.vision.estimator import PoseEkf
from sandbox.sensing.vision.spec import EkfSpec
from sandbox.sim.runner import run_level
from sandbox.world.level import load_level
from sandbox.world.robot import RP6
from sandbox.world.types import Pose, WheelSpeeds
from tests.conftest import ROOT

ICRS = EkfSpec(y_icr_left_m=0.06, y_icr_right_m=-0.06, x_icr_v_m=0.0, bias_walk=0.0)


ORIGIN = Pose(0.0, 0.0, 0.0)


def filter_at(pose: Pose = ORIGIN) -> PoseEkf:
    ekf = PoseEkf(RP6, ICRS)
    ekf.reset(0.0, pose, WheelSpeeds(4.0, 4.0))
    return ekf


def test_equal_wheels_drive_straight_at_the_belt_speed() -> None:
    # V_l = V_r = w r_w: eq. (4) gives r = 0 and u = V.
    ekf = filter_at(Pose(1.0, 2.0, 0.5))
    for k in range(1, 51):
        ekf.predict(k * 0.02, WheelSpeeds(4.0, 4.0))
    distance = 4.0 * RP6.wheel_radius_m * 1.0
    assert ekf.pose.x == pytest.approx(1.0 + distance * math.cos(0.5), abs=1e-12)
    assert ekf.pose.y == pytest.approx(2.0 + distance * math.sin(0.5), abs=1e-12)
    assert ekf.pose.theta == pytest.approx(0.5, abs=1e-12)


def test_turn_rate_follows_the_icr_span() -> None:
    # r = (V_r - V_l) / (y_ICRl - y_ICRr) = (2 rad/s x r_w) / 0.12 m.
    ekf = filter_at()
    ekf.reset(0.0, Pose(0.0, 0.0, 0.0), WheelSpeeds(-1.0, 1.0))
    for k in range(1, 51):
        ekf.predict(k * 0.02, WheelSpeeds(-1.0, 1.0))
    assert ekf.pose.theta == pytest.approx(2.0 * RP6.wheel_radius_m / 0.12, rel=1e-9)


def test_a_delayed_update_equals_the_same_update_on_time() -> None:
    wheels = [WheelSpeeds(4.0 + 0.1 * k, 4.5 - 0.05 * k) for k in range(11)]
    z = Pose(0.012, 0.004, 0.03)
    on_time, delayed = filter_at(), filter_at()
    for k in range(1, 11):
        on_time.predict(k * 0.02, wheels[k])
        if k == 5:
            on_time.update(0.1, z)
    for k in range(1, 11):
        delayed.predict(k * 0.02, wheels[k])
    delayed.update(0.1, z)  # arrives 0.1 s late: rolled back and predicted again
    np.testing.assert_allclose(delayed.covariance, on_time.covariance, atol=1e-15)
    assert delayed.pose.x == pytest.approx(on_time.pose.x, abs=1e-12)
    assert delayed.pose.theta == pytest.approx(on_time.pose.theta, abs=1e-12)


def test_mahalanobis_distance_and_the_gate() -> None:
    ekf = filter_at()
    ekf.predict(0.02, WheelSpeeds(4.0, 4.0))
    p = ekf.covariance[:3, :3]
    sp = ICRS
    r = np.diag([sp.position_sigma_m**2] * 2 + [sp.heading_sigma_rad**2])
    s = ekf.pose
    z = Pose(s.x + 0.003, s.y - 0.002, s.theta + 0.02)
    y = np.array([0.003, -0.002, 0.02])
    expected = float(y @ np.linalg.inv(p + r) @ y)
    fused = ekf.update(0.02, z)
    assert fused.nis == pytest.approx(expected, rel=1e-9)
    assert fused.accepted == (expected <= 11.34)
    # A heading turned by pi is thousands of sigmas away: gated, the state untouched.
    before = ekf.pose
    flipped = ekf.update(0.02, Pose(before.x, before.y, before.theta + math.pi))
    assert not flipped.accepted and flipped.nis > 1000
    assert ekf.pose == before


def test_webcam_and_filter_in_the_loop_with_a_dropout() -> None:
    # The shipped vision level (webcam preset), the filter on, a hand over the robot for
    # 1 s from t = 6 s: the estimate stays within the goals (3 mm RMS, 1 cm in the gap).
    level = load_level(
        ROOT / "levels" / "paper-circle-vision.toml",
        [
            'sensor.estimator="ekf"',
            'sensor.camera.occluders=[{kind="hand", size_m=[0.15, 0.15], t_start_s=6.0, '
            "t_end_s=7.0}]",
        ],
    )
    result = run_level(level, controller="icr-smc", duration_s=9.0, plots=False)
    s = result.summary
    assert s["rms_vision_position_error_m"] <= 0.003
    c = result.sim.log.columns()
    gap = (c["t"] >= 6.2) & (c["t"] < 7.0)
    assert np.all(c["valid"][gap] == 0.0)  # the hand is seen and rejected
    error = np.hypot(c["x_est"] - c["x"], c["y_est"] - c["y"])
    assert error[(c["t"] >= 6.0) & (c["t"] < 7.5)].max() <= 0.01
    assert np.all(c["sd_x"] > 0) and np.any(c["nis"] > 0)
