"""The ICR-aware controller: its mapping, its lead, and its promise on the shipped levels."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from controllers import make_controller
from controllers.icr import IcrSmc, identified_icr
from sandbox.sim.drive import twist_to_wheels
from sandbox.sim.runner import run_level
from sandbox.world.level import load_level
from sandbox.world.robot import RP6
from sandbox.world.types import Observation, Pose, ReferenceSample, TwistCommand, WheelSpeeds
from tests.conftest import shipped_level_paths


def circle_obs(t: float, pose: Pose) -> Observation:
    speed, radius = 0.1, 0.8
    w = speed / radius
    a = w * t
    ref = ReferenceSample(
        t=t,
        x=radius * math.sin(a),
        y=radius * (1 - math.cos(a)),
        theta=a,
        dx=speed * math.cos(a),
        dy=speed * math.sin(a),
        ddx=-speed * w * math.sin(a),
        ddy=speed * w * math.cos(a),
        u_d=speed,
        v_d=0.0,
        r_d=w,
        du_d=0.0,
    )
    return Observation(t, 0.02, pose, ref, WheelSpeeds(0.0, 0.0))


def test_reduces_to_smc1_with_eq19_when_the_icrs_are_the_track_lines() -> None:
    c = RP6.half_gauge_m
    icr = make_controller(
        "icr-smc",
        {"y_icr_left_m": c, "y_icr_right_m": -c, "x_icr_v_m": 0.0, "lag_lead": False, "ki1": 0.0},
    )
    smc1 = make_controller("smc1")
    rng = np.random.default_rng(0)
    icr.reset(RP6, rng)
    smc1.reset(RP6, rng)
    for t, pose in ((0.0, Pose(0.05, -0.1, 0.3)), (3.0, Pose(0.2, 0.1, -0.4))):
        obs = circle_obs(t, pose)
        twist = smc1.control(obs)
        assert isinstance(twist, TwistCommand)
        expected = twist_to_wheels(twist, RP6)
        got = icr.control(obs)
        assert isinstance(got, WheelSpeeds)
        assert got.left == pytest.approx(expected.left, abs=1e-12)
        assert got.right == pytest.approx(expected.right, abs=1e-12)


def test_uses_the_identified_icrs_by_default() -> None:
    ctrl = make_controller("icr-smc")
    assert isinstance(ctrl, IcrSmc)
    ctrl.reset(RP6, np.random.default_rng(0))
    assert ctrl.icr is None  # identified where the level runs: at the first step
    obs = circle_obs(0.0, Pose(0.0, 0.0, 0.0))
    ctrl.control(obs)
    assert ctrl.icr is not None
    y_left, y_right, x_v = ctrl.icr
    ref = obs.reference
    assert (y_left, y_right, x_v) == identified_icr(RP6, round(ref.u_d, 4), round(abs(ref.r_d), 4))
    assert y_left > RP6.half_gauge_m and y_right < -RP6.half_gauge_m  # outside the tracks


def test_lead_cancels_a_first_order_lag_on_a_ramp() -> None:
    """W_cmd = W + tau dW/dt: a first-order lag driven by it follows a ramp W exactly."""
    c = RP6.half_gauge_m
    params = {"y_icr_left_m": c, "y_icr_right_m": -c, "x_icr_v_m": 0.0, "ki1": 0.0}
    lead = make_controller("icr-smc", params)
    plain = make_controller("icr-smc", {**params, "lag_lead": False})
    lead.reset(RP6, np.random.default_rng(0))
    plain.reset(RP6, np.random.default_rng(0))
    tau = RP6.wheel_time_constant_s
    previous = None
    for k in range(3):  # the robot 5 cm outside a circle, so the commands change
        obs = circle_obs(0.02 * k, Pose(0.0, -0.05 - 0.002 * k, 0.0))
        want, got = plain.control(obs), lead.control(obs)
        assert isinstance(want, WheelSpeeds) and isinstance(got, WheelSpeeds)
        if previous is not None:
            assert got.left == pytest.approx(want.left + tau / 0.02 * (want.left - previous.left))
        previous = want


@pytest.mark.parametrize("path", shipped_level_paths(), ids=lambda p: p.stem)
def test_beats_both_paper_strategies_on_every_shipped_level(path: Path) -> None:
    """Lower error than strategy 1 (printed and exact) and strategy 2 where the ICRs matter.

    The ICR mapping corrects the effective gauge (chi) and the sway (x_ICRv), both of which
    act only while the robot turns. On a straight line under Coulomb friction there is
    nothing left for it (or its integral) to correct, the belts' slip being
    (f_r / mu) v_eps, 8 um/s: there it beats them or stays within 1 mm.
    Through an uncalibrated camera both track the same biased estimate: within 1 mm of
    each other.
    """
    level = load_level(path)
    figures = {
        name: run_level(level, controller=name, plots=False).summary[
            "max_position_error_after_settle_m"
        ]
        for name in ("icr-smc", "smc1", "smc1-paper", "smc2")
    }
    ours = figures.pop("icr-smc")
    beats = all(ours < other for other in figures.values())
    if level.trajectory.kind == "line":
        assert beats or ours < 1e-3, figures
    elif path.stem.endswith("-uncalibrated"):
        assert abs(ours - figures["smc1"]) < 1e-3, figures
        assert all(ours < figures[name] for name in ("smc1-paper", "smc2")), figures
    else:
        assert beats, figures
