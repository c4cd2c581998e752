"""The kinematic backend against the closed-form motion of eq. (3)-(4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sandbox.backends.kinematic import KinematicBackend
from sandbox.sim.drive import lag_factor, saturate, twist_to_wheels
from sandbox.world.level import validate_level
from sandbox.world.robot import RP6
from sandbox.world.types import Pose, TwistCommand, WheelMapping, WheelSpeeds
from tests.conftest import BASE_LEVEL, merge


def backend(extra: dict | None = None, seed: int = 0) -> KinematicBackend:
    # The step counts below are written for 500 Hz.
    level = validate_level(merge(merge(BASE_LEVEL, {"timing": {"physics_hz": 500.0}}), extra or {}))
    return KinematicBackend(level, np.random.default_rng(seed))


def test_no_lag_arc_matches_closed_form() -> None:
    kb = backend({"robot": {"wheel_time_constant_s": 0.0}, "kinematic": {"x_icr_v_m": 0.0}})
    kb.reset(Pose(1.0, 1.0, 0.3))
    wl, wr = 2.0, 6.0
    kb.advance(WheelSpeeds(wl, wr), 1000)  # 2 s at 500 Hz
    radius, d = RP6.wheel_radius_m, RP6.track_gauge_m
    u = radius * (wl + wr) / 2
    r = radius * (wr - wl) / d
    t = 2.0
    theta = 0.3 + r * t
    x = 1.0 + u / r * (math.sin(theta) - math.sin(0.3))
    y = 1.0 - u / r * (math.cos(theta) - math.cos(0.3))
    pose = kb.state().pose
    assert pose.x == pytest.approx(x, abs=1e-12)
    assert pose.y == pytest.approx(y, abs=1e-12)
    assert pose.theta == pytest.approx(theta, abs=1e-12)


def test_left_turn_has_positive_yaw_rate_and_sway_sign() -> None:
    """Our frame: r = (V_r - V_l)/(y_l - y_r) > 0 for V_r > V_l, and v = -x_ICRv r."""
    kb = backend({"robot": {"wheel_time_constant_s": 0.0}, "kinematic": {"x_icr_v_m": 0.02}})
    kb.advance(WheelSpeeds(2.0, 6.0), 10)
    twist = kb.state().twist
    assert twist.r > 0
    assert twist.v == pytest.approx(-0.02 * twist.r)
    assert twist.v < 0  # the rear slides outward of a left turn (v = -x_ICRv r, x_ICRv > 0)


def test_x_icr_v_drawn_from_seed_within_half_gauge() -> None:
    values = [backend(seed=s).x_icr_v for s in range(20)]
    half = RP6.track_gauge_m / 2
    assert all(-half <= v <= half for v in values)
    assert len(set(values)) == 20
    assert backend(seed=3).x_icr_v == backend(seed=3).x_icr_v


def test_wheel_lag_is_first_order() -> None:
    kb = backend({"kinematic": {"x_icr_v_m": 0.0}})
    tau = RP6.wheel_time_constant_s
    steps = round(tau * 500)  # one time constant
    kb.advance(WheelSpeeds(5.0, 5.0), steps)
    assert kb.state().wheels.left == pytest.approx(5.0 * (1 - math.exp(-1)), rel=1e-9)
    assert lag_factor(0.002, 0.0) == 1.0


def test_twist_mapping_eq_18_19() -> None:
    paper = twist_to_wheels(TwistCommand(-0.05, 0.0, 0.0, WheelMapping.PAPER), RP6)
    signed = twist_to_wheels(TwistCommand(-0.05, 0.0, 0.0, WheelMapping.SIGNED), RP6)
    assert paper.left == pytest.approx(2.0) and paper.right == pytest.approx(2.0)
    assert signed.left == pytest.approx(-2.0) and signed.right == pytest.approx(-2.0)
    turn = twist_to_wheels(TwistCommand(0.1, 0.0, 1.0), RP6)
    assert turn.right > turn.left
    assert (turn.right - turn.left) * RP6.wheel_radius_m / RP6.track_gauge_m == pytest.approx(1.0)
    sway = twist_to_wheels(TwistCommand(0.06, 0.08, 0.0, WheelMapping.PAPER), RP6)
    assert sway.left == pytest.approx(0.1 / RP6.wheel_radius_m)


def test_saturation_keeps_curvature() -> None:
    fast = twist_to_wheels(TwistCommand(0.5, 0.0, 2.0), RP6)
    assert max(abs(fast.left), abs(fast.right)) == pytest.approx(RP6.max_wheel_speed_radps)
    ratio_in = (0.5 * 2 - RP6.track_gauge_m * 2.0) / (0.5 * 2 + RP6.track_gauge_m * 2.0)
    assert fast.left / fast.right == pytest.approx(ratio_in)
    assert saturate(WheelSpeeds(1.0, -2.0), 10.0) == WheelSpeeds(1.0, -2.0)
