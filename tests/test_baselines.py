"""The field's baselines and the ICR-adaptive controller: laws, constraints, the EKF.

Convergence from the large errors and the contract over every level are in
``test_closed_loop.py`` (parametrised over the registered controllers); here each law is
checked against an independent statement of what it must do.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from controllers import make_controller
from controllers.icr_adaptive import IcrAdaptive, predict
from controllers.lqr import discrete_error_model
from controllers.mpc import Mpc
from controllers.pure_pursuit import PurePursuit, arc_point
from controllers.stanley import Stanley
from sandbox.sim.log import read_csv
from sandbox.sim.runner import run_level
from sandbox.world.errors import ParameterError
from sandbox.world.level import load_level
from sandbox.world.robot import RP6
from sandbox.world.types import Observation, Pose, TwistCommand, WheelSpeeds
from tests.conftest import LEVELS
from tests.test_controllers_math import PATHS, observe, pose_from_error, reference

NEW = ["pure-pursuit", "stanley", "lqr", "mpc", "icr-adaptive"]


def built(name: str, params: dict[str, Any] | None = None) -> Any:
    ctrl = make_controller(name, params or {})
    ctrl.reset(RP6, np.random.default_rng(0))
    return ctrl


def twist_of(cmd: TwistCommand | WheelSpeeds) -> tuple[float, float]:
    """(u, r) of a command by eq. (19) with the real gauge."""
    if isinstance(cmd, TwistCommand):
        return cmd.u, cmd.r
    rad, d = RP6.wheel_radius_m, RP6.track_gauge_m
    return rad * (cmd.left + cmd.right) / 2, rad * (cmd.right - cmd.left) / d


@pytest.mark.parametrize("name", ["pure-pursuit", "stanley", "lqr"])
@pytest.mark.parametrize("path", ["circle", "cw-circle"])  # the others exceed u_max
def test_on_the_reference_the_command_is_the_reference_motion(name: str, path: str) -> None:
    """Zero error: every law must return (u_d, r_d), or it would leave the path."""
    ref = reference(PATHS[path], 3.0)
    u, r = twist_of(built(name).control(observe(ref.pose, ref)))
    assert u == pytest.approx(ref.u_d, rel=1e-9, abs=1e-12)
    assert r == pytest.approx(ref.r_d, rel=1e-9, abs=1e-12)


def test_mpc_on_the_reference_settles_to_the_feedforward_wheels() -> None:
    ref = reference(PATHS["circle"], 0.0)
    ctrl = built("mpc")
    wl = (ref.u_d - RP6.half_gauge_m * ref.r_d) / RP6.wheel_radius_m
    wr = (ref.u_d + RP6.half_gauge_m * ref.r_d) / RP6.wheel_radius_m
    obs = Observation(0.0, 0.02, ref.pose, ref, WheelSpeeds(wl, wr))
    for _ in range(5):
        cmd = ctrl.control(obs)
    assert isinstance(cmd, WheelSpeeds)
    assert cmd.left == pytest.approx(wl, abs=0.01) and cmd.right == pytest.approx(wr, abs=0.01)


def test_pure_pursuit_goal_lies_on_the_reference_circle() -> None:
    """The goal is on the osculating circle: its distance to the centre is the radius."""
    ref = reference(PATHS["circle"], 2.0)  # centre (1.2, 1.3), radius 0.8
    for arc in (0.1, 0.4, 1.0):
        x, y, heading = arc_point(ref, arc)
        assert math.hypot(x - 1.2, y - 1.3) == pytest.approx(0.8, rel=1e-12)
        assert heading - ref.theta == pytest.approx(arc / 0.8)  # arc / radius


def test_pure_pursuit_turns_towards_a_goal_behind_and_speed_scales_the_lookahead() -> None:
    ref = reference(PATHS["circle"], 0.0)
    behind = Pose(ref.x, ref.y, ref.theta + math.pi - 0.3)  # goal behind, to the right
    cmd = built("pure-pursuit").control(observe(behind, ref))
    assert isinstance(cmd, TwistCommand)
    assert cmd.u == 0.0 and cmd.r == pytest.approx(-1.0)  # stops and turns at omega_turn
    off = pose_from_error(ref, 0.0, 0.05, 0.0)
    near = built("pure-pursuit").control(observe(off, ref))
    far = built("pure-pursuit", {"lookahead_time_s": 5.0}).control(observe(off, ref))
    assert isinstance(near, TwistCommand) and isinstance(far, TwistCommand)
    assert near.r < far.r < ref.r_d  # a longer lookahead corrects more gently


def test_stanley_front_error_decays_at_rate_k_on_a_line() -> None:
    """Stanley's property: e_f' = -k e_f, so e_f(t) = e_f(0) exp(-k t) for a unicycle."""
    k = 0.8
    ctrl = Stanley(Stanley.Params(k=k, k_soft=1e-6, kx=0.0))
    ctrl.reset(RP6, np.random.default_rng(0))
    speed, lead = 0.1, ctrl.params.wheelbase_m
    x, y, th, h = 0.0, 0.03, 0.0, 1e-4
    for i in range(int(2.0 / h)):
        t = i * h
        ref = reference(lambda s: (speed * s, 0.0, speed, 0.0, 0.0, 0.0), t)
        cmd = ctrl.control(Observation(t, h, Pose(x, y, th), ref, WheelSpeeds(0, 0)))
        assert isinstance(cmd, TwistCommand)
        x += h * cmd.u * math.cos(th)
        y += h * cmd.u * math.sin(th)
        th += h * cmd.r
    front = y + lead * math.sin(th)
    assert front == pytest.approx(0.03 * math.exp(-k * 2.0), rel=0.01)


def test_lqr_error_model_is_the_exact_zero_order_hold() -> None:
    u_d, dt = 0.15, 0.02
    a_c = np.array([[0, 0, 0], [0, 0, u_d], [0, 0, 0]], dtype=float)
    b_c = np.array([[1, 0], [0, 0], [0, 1]], dtype=float)
    big = np.zeros((5, 5))
    big[:3, :3], big[:3, 3:] = a_c, b_c
    exact = expm(big * dt)
    a, b = discrete_error_model(u_d, dt)
    assert np.allclose(a, exact[:3, :3], atol=1e-15) and np.allclose(b, exact[:3, 3:], atol=1e-15)


def test_lqr_schedule_is_stabilising_and_interpolates() -> None:
    ctrl = built("lqr")
    ref = reference(PATHS["circle"], 0.0)
    ctrl.control(observe(ref.pose, ref))  # builds the schedule for dt = 0.02
    for u_d in (0.02, 0.07, 0.2):
        a, b = discrete_error_model(u_d, 0.02)
        assert max(abs(np.linalg.eigvals(a - b @ ctrl.gain(u_d)))) < 1.0
    lo, hi = ctrl.gain(0.02), ctrl.gain(float(ctrl._speeds[1]))
    mid = ctrl.gain(0.5 * (0.02 + float(ctrl._speeds[1])))
    assert np.allclose(mid, 0.5 * (lo + hi))


def test_mpc_respects_wheel_speed_and_acceleration_limits_along_a_run() -> None:
    level = load_level(LEVELS / "paper-line-large-error.toml")
    accel = 20.0
    result = run_level(
        level,
        controller="mpc",
        params={"max_wheel_accel_radps2": accel},
        backend="kinematic",
        duration_s=8.0,
        plots=False,
    )
    c = result.sim.log.columns()
    dt = result.sim.control_dt
    for side in ("wl_cmd", "wr_cmd"):
        assert np.max(np.abs(c[side])) <= level.robot.max_wheel_speed_radps + 1e-9
        steps = np.abs(np.diff(np.concatenate([[0.0], c[side]])))
        assert np.max(steps) <= accel * dt * (1 + 1e-3)
        assert np.max(steps) > 0.9 * accel * dt  # the large error does push on the limit
    assert np.all(c["wl_cmd"] + c["wr_cmd"] >= -1e-3)  # the surge floor (to the QP tolerance)


def test_ekf_prediction_jacobian_matches_finite_differences() -> None:
    s = np.array([0.3, -0.2, 0.7, 0.061, -0.057, 0.012])
    out, jac = predict(s, 0.09, 0.13, 0.02)
    eps = 1e-7
    for j in range(6):
        ds = np.zeros(6)
        ds[j] = eps
        column = predict(s + ds, 0.09, 0.13, 0.02)[0] - predict(s - ds, 0.09, 0.13, 0.02)[0]
        assert np.allclose(jac[:, j], column / (2 * eps), atol=1e-8)
    # and the prediction is eq. (4): r = (V_r - V_l) / (y_l - y_r)
    assert out[2] - s[2] == pytest.approx(0.02 * 0.04 / 0.118)


def test_icr_adaptive_finds_the_kinematic_backends_icrs(tmp_path: Path) -> None:
    """On the kinematic backend eq. (4) is the truth, with ICRs the level sets; starting
    12 mm off (within the band), the filter must find them and log them with variances."""
    truth = {"y_icr_left_m": 0.062, "y_icr_right_m": -0.055, "x_icr_v_m": 0.02}
    level = load_level(
        LEVELS / "figure-eight.toml", [f"kinematic.{k}={v}" for k, v in truth.items()]
    )
    start = {"y_icr_left_m": 0.05, "y_icr_right_m": -0.066, "x_icr_v_m": 0.008}
    # A slow random walk: the ICRs here are constant, so the variances must shrink well
    # below their initial value (the default walk trades that for speed on a new floor).
    ctrl = make_controller("icr-adaptive", {**start, "icr_walk": 0.003})
    result = run_level(
        level, controller=ctrl, backend="kinematic", duration_s=30.0, out_dir=tmp_path
    )
    assert isinstance(ctrl, IcrAdaptive)
    for got, want in zip(ctrl.estimate, truth.values(), strict=True):
        assert got == pytest.approx(want, abs=0.002)  # 2 mm: within 4 % of the gauge
    initial = ctrl.params.icr_initial_std_m**2
    assert all(v < 0.5 * initial for v in ctrl.variances)  # and it learnt from the turns
    cols, _ = read_csv(tmp_path / "log.csv")
    assert cols["icr_y_left"][0] == pytest.approx(0.05)
    assert cols["icr_x_v_var"][-1] < cols["icr_x_v_var"][0]
    assert (tmp_path / "controller.png").stat().st_size > 10_000
    assert result.summary["error"] is None


def test_icr_adaptive_does_not_learn_from_straight_driving() -> None:
    """On a line r = 0: the ICRs are unobservable and the gate must keep them."""
    level = load_level(
        LEVELS / "paper-line.toml", ["kinematic.y_icr_left_m=0.07", "kinematic.x_icr_v_m=0.0"]
    )
    ctrl = make_controller(
        "icr-adaptive", {"y_icr_left_m": 0.05, "y_icr_right_m": -0.05, "x_icr_v_m": 0.0}
    )
    run_level(level, controller=ctrl, backend="kinematic", duration_s=10.0, plots=False)
    assert isinstance(ctrl, IcrAdaptive)
    assert ctrl.estimate == (0.05, -0.05, 0.0)


def test_icr_adaptive_follows_the_floor_onto_the_tile() -> None:
    """terrain-circle: carpet (the robot's own floor) to 7.8 s, then polished tile, which
    moves the ICRs (less lateral grip). Once on the tile a while, the estimates are those
    ``identify`` finds on a tile floor for a left turn, within 10 %, and the tracking error
    there is well below that of ``icr-smc``, whose ICRs stay the carpet's."""
    from sandbox.tools.identify import fits_by_turn_direction, identify_icr

    level = load_level(LEVELS / "terrain-circle.toml")
    tile = level.terrain[0]
    assert tile.name == "polished tile"
    on_tile = level.model_copy(
        update={
            "robot": level.robot.model_copy(
                update={
                    "mu_long": tile.mu_long,
                    "mu_lat": tile.mu_lat,
                    "rolling_resistance": tile.rolling_resistance,
                }
            ),
            "terrain": [],
        }
    )
    expected = fits_by_turn_direction(identify_icr(on_tile))["left"]
    carpet = identify_icr(level)
    assert carpet.chi > 1.05 * expected.chi  # the floors' ICRs differ enough to matter

    errors = {}
    for name in ("icr-smc", "icr-adaptive"):
        ctrl = make_controller(name)
        sim = run_level(level, controller=ctrl, duration_s=21.0, plots=False).sim
        cols = list(sim.log.columns())
        a = sim.log.array()
        t = a[:, cols.index("t")]
        window = (t >= 15.0) & (t <= 21.0)  # on the tile, after the change
        err = np.hypot(
            a[:, cols.index("x")] - a[:, cols.index("x_ref")],
            a[:, cols.index("y")] - a[:, cols.index("y_ref")],
        )
        errors[name] = float(np.sqrt(np.mean(err[window] ** 2)))
        if name == "icr-adaptive":
            last = (t >= 20.0) & (t <= 21.0)
            y_left = a[last, cols.index("icr_y_left")].mean()
            y_right = a[last, cols.index("icr_y_right")].mean()
            assert y_left == pytest.approx(expected.y_icr_left_m, rel=0.1)
            assert y_right == pytest.approx(expected.y_icr_right_m, rel=0.1)
    assert errors["icr-adaptive"] < 0.5 * errors["icr-smc"]


MPC_OBS = st.builds(
    lambda path, t, e1, e2, e3: observe(
        pose_from_error(reference(PATHS[path], t), e1, e2, e3), reference(PATHS[path], t)
    ),
    st.sampled_from(sorted(PATHS)),
    st.floats(0.0, 60.0),
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
    st.floats(-4.0, 4.0),
)


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(NEW), obs=MPC_OBS)
def test_new_controllers_give_finite_commands(name: str, obs: Observation) -> None:
    cmd = built(name).control(obs)
    assert all(math.isfinite(v) for v in cmd[:2])


@pytest.mark.parametrize(
    ("name", "params"),
    [
        ("pure-pursuit", {"lookahead_m": 0.0}),
        ("pure-pursuit", {"look": 1.0}),
        ("stanley", {"max_steer_rad": 2.0}),
        ("stanley", {"k": -1.0}),
        ("lqr", {"e2_max_m": 0.0}),
        ("mpc", {"horizon_steps": 1}),
        ("mpc", {"max_wheel_accel_radps2": 0.0}),
        ("icr-adaptive", {"pose_std_m": 0.0}),
        ("icr-adaptive", {"y_icr_left_m": -0.05}),
    ],
)
def test_bad_parameters_raise(name: str, params: dict[str, Any]) -> None:
    with pytest.raises(ParameterError):
        make_controller(name, params)


def test_classes_are_the_registered_ones() -> None:
    assert isinstance(make_controller("pure-pursuit"), PurePursuit)
    assert isinstance(make_controller("mpc"), Mpc)


@pytest.mark.parametrize("name", ["mpc", "icr-adaptive"])
def test_stateful_controllers_are_deterministic(name: str) -> None:
    """Same level, controller and seed: bit-identical logs (the warm starts, the filter)."""
    level = load_level(LEVELS / "paper-circle-stones.toml")
    logs = [
        run_level(level, controller=name, seed=3, duration_s=4.0, plots=False).sim.log
        for _ in range(2)
    ]
    first, second = (log.columns() for log in logs)
    assert first.keys() == second.keys()
    for key in first:
        assert np.array_equal(first[key], second[key], equal_nan=True), key
