"""Tests of the pymunk physics backend (sandbox.backends.physics)."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sandbox.backends import Backend, make_backend
from sandbox.backends.physics import (
    RELINEARISATIONS,
    PhysicsBackend,
    bump_height,
    bump_slope,
    contact_friction,
    rolling_resistance,
)
from sandbox.backends.physics.motors import no_load_speed_radps
from sandbox.sim.drive import lag_factor
from sandbox.world.level import Level, validate_level
from sandbox.world.robot import GRAVITY, RobotSpec
from sandbox.world.types import Pose, WheelSpeeds

IDEAL_WHEELS = {
    "battery_voltage_v": 1e9,
    "speed_loop_kp_v_s_per_rad": 1e8,
    "speed_loop_ki_v_per_rad": 0.0,
}
"""A speed loop so stiff, on a battery so large, that the belts are speed sources (the
load moves them by R F / (A k_p) < 1e-8 rad/s): for tests of the friction step itself."""


def make_level(
    robot: dict[str, Any] | None = None,
    stones: list[dict[str, Any]] | None = None,
    start: tuple[float, float, float] = (1.2, 1.35, 0.0),
    walls: bool = True,
) -> Level:
    return validate_level(
        {
            "name": "test",
            "start": {"x_m": start[0], "y_m": start[1], "theta_deg": start[2]},
            "trajectory": {"kind": "line", "start_m": [0.0, 0.0]},
            "arena": {"walls": walls},
            "robot": robot or {},
            "stones": stones or [],
            # The step counts below are written for 500 Hz.
            "timing": {"physics_hz": 500.0},
        }
    )


def make(level: Level) -> PhysicsBackend:
    return PhysicsBackend(level, np.random.default_rng(0))


def footprint(pose: Pose, spec: RobotSpec) -> list[tuple[float, float]]:
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    return [
        (pose.x + c * dx - s * dy, pose.y + s * dx + c * dy)
        for dx in (-0.5 * spec.length_m, 0.5 * spec.length_m)
        for dy in (-0.5 * spec.width_m, 0.5 * spec.width_m)
    ]


# --------------------------------------------------------------------------- friction model

slips = st.floats(-5.0, 5.0, allow_nan=False)
mus = st.floats(0.05, 1.5)


@given(sx=slips, sy=slips, load=st.floats(0.01, 50.0), mux=mus, muy=mus)
def test_friction_opposes_slip_and_stays_inside_the_ellipse(
    sx: float, sy: float, load: float, mux: float, muy: float
) -> None:
    fx, fy = contact_friction(sx, sy, load, mux, muy, 0.015)
    assert fx * sx <= 0.0 and fy * sy <= 0.0  # componentwise against the slip
    assert fx * sx + fy * sy <= 0.0
    assert (fx / mux) ** 2 + (fy / muy) ** 2 <= load**2 * (1.0 + 1e-12)
    assert math.hypot(fx, fy) <= max(mux, muy) * load * (1.0 + 1e-12)


def test_friction_saturates_at_coulomb() -> None:
    load, eps = 2.0, 0.015
    # Large slip: the force approaches mu N along the slip, on the ellipse.
    fx, fy = contact_friction(3.0, 0.0, load, 0.8, 0.5, eps)
    assert fx == pytest.approx(-0.8 * load, rel=1e-4) and fy == 0.0
    fx, fy = contact_friction(0.0, -3.0, load, 0.8, 0.5, eps)
    assert fy == pytest.approx(0.5 * load, rel=1e-4) and fx == 0.0
    fx, fy = contact_friction(2.0, 2.0, load, 0.8, 0.5, eps)
    assert (fx / 0.8) ** 2 + (fy / 0.5) ** 2 == pytest.approx(load**2, rel=1e-4)
    # Small slip: viscous, slope mu N / eps.
    fx, _ = contact_friction(1e-6, 0.0, load, 0.8, 0.8, eps)
    assert fx == pytest.approx(-0.8 * load * 1e-6 / eps, rel=1e-6)
    assert contact_friction(0.0, 0.0, load, 0.8, 0.8, eps) == (0.0, 0.0)


def test_rolling_resistance_opposes_motion() -> None:
    # Far above v_eps it is f_r N against the motion (to (v_eps / v)^2 / 2 = 1e-5).
    assert rolling_resistance(0.2, 1.0, 0.03, 0.001) == pytest.approx(-0.03, rel=2e-5)
    assert rolling_resistance(-0.2, 1.0, 0.03, 0.001) == pytest.approx(0.03, rel=2e-5)
    assert rolling_resistance(0.0, 1.0, 0.03, 0.001) == 0.0


def test_bump_profile_slope_is_its_derivative() -> None:
    radius, height = 0.02, 0.005
    assert bump_height(0.0, radius, height) == height
    assert bump_height(radius, radius, height) == 0.0
    assert bump_slope(0.0, radius, height) == 0.0
    assert bump_slope(radius * 1.5, radius, height) == 0.0
    for rho in np.linspace(0.001, 0.019, 7):
        h = 1e-7
        numeric = (bump_height(rho - h, radius, height) - bump_height(rho + h, radius, height)) / (
            2 * h
        )
        assert bump_slope(rho, radius, height) == pytest.approx(numeric, rel=1e-5)


# --------------------------------------------------------------------------- stability


@pytest.mark.parametrize(
    "robot,hz",
    [
        ({"mu_long": 1.2, "mu_lat": 1.2}, 500.0),
        ({"mu_lat": 1.6}, 250.0),
        ({"mu_long": 1.5, "mu_lat": 3.0, "slip_epsilon_mps": 1e-5}, 50.0),
        ({}, 50.0),
    ],
)
def test_any_friction_and_step_is_accepted_and_stays_bounded(
    robot: dict[str, Any], hz: float
) -> None:
    # The implicit step has no stability limit: settings the explicit step refused run,
    # and a hard reversal of the belts never drives the body faster than the belts. The
    # speed loop may overshoot a jump of the command, but a belt never runs faster than
    # the motor's no-load speed (its back-EMF would exceed the battery).
    level = validate_level(
        {
            "name": "test",
            "start": {"x_m": 1.2, "y_m": 1.35},
            "trajectory": {"kind": "line", "start_m": [0.0, 0.0]},
            "robot": {"wheel_time_constant_s": 0.0, **robot},
            "timing": {"physics_hz": hz, "control_hz": 50.0},
        }
    )
    backend = make(level)
    radius = level.robot.wheel_radius_m
    fastest = belts = 0.0
    for command in ((10.0, 10.0), (-10.0, -10.0), (10.0, -10.0), (-10.0, 10.0)):
        for _ in range(int(hz)):  # one second each
            backend.advance(WheelSpeeds(*command), 1)
            state = backend.state()
            twist = state.twist
            assert all(math.isfinite(v) for v in twist)
            fastest = max(fastest, math.hypot(twist.u, twist.v))
            belts = max(belts, radius * max(abs(state.wheels.left), abs(state.wheels.right)))
    assert fastest <= belts * (1.0 + 1e-9)
    assert belts <= radius * no_load_speed_radps(level.robot) * (1.0 + 1e-9)


def test_a_sliding_contact_never_reverses_its_slip() -> None:
    # One dimension of the step: a body sliding at s over a still belt stops at
    # s rho / (rho + mu g dt) per step: the slip keeps its sign and shrinks.
    level = validate_level(
        {
            "name": "test",
            "start": {"x_m": 1.2, "y_m": 1.35},
            "trajectory": {"kind": "line", "start_m": [0.0, 0.0]},
            "robot": {"rolling_resistance": 0.0, "slip_epsilon_mps": 1e-4, **IDEAL_WHEELS},
            "timing": {"physics_hz": 50.0, "control_hz": 50.0},
        }
    )
    backend = make(level)
    backend._body.velocity = (0.2, 0.0)
    speeds = [0.2]
    for _ in range(20):
        backend.advance(WheelSpeeds(0.0, 0.0), 1)
        speeds.append(backend.state().twist.u)
    assert all(0.0 <= b <= a for a, b in itertools.pairwise(speeds))
    # The first step: each solve is s' = s / (1 + c / rho), with rho the previous
    # solve's slip (first the current one), approaching backward Euler's s - c.
    c = 0.8 * GRAVITY / 50.0
    guess = 0.2
    for _ in range(1 + RELINEARISATIONS):
        guess = 0.2 / (1.0 + c / guess)
    assert speeds[1] == pytest.approx(guess, rel=1e-6)
    assert 0.2 - c < speeds[1] < 0.2
    # Once the slip s is below v_eps, rho <= sqrt(2) v_eps: each step divides it by at
    # least (rho + c) / rho > 1000.
    small = [k for k, v in enumerate(speeds) if 0.0 < v < 1e-4]
    assert small and all(speeds[k + 1] <= 1e-3 * speeds[k] for k in small if k + 1 < 21)


@pytest.mark.parametrize("command", [(10.0, 10.0), (10.0, -10.0), (10.0, 4.0)])
def test_step_response_does_not_ring(command: tuple[float, float]) -> None:
    # Instant belt speeds (no wheel lag, ideal wheels) are the hardest case for a
    # friction step.
    backend = make(make_level(robot={"wheel_time_constant_s": 0.0, **IDEAL_WHEELS}))
    twists = []
    for _ in range(500):
        backend.advance(WheelSpeeds(*command), 1)
        twist = backend.state().twist
        twists.append((twist.u, twist.r))
    arr = np.array(twists)
    final = arr[-1]
    for j in range(2):
        # (A component that is zero by symmetry carries rounding noise of ~1e-17.)
        span = max(abs(final[j]), 1e-6)
        overshoot = np.max(np.abs(arr[:, j])) - abs(final[j])
        assert overshoot <= 1e-3 * span
        assert np.max(np.abs(np.diff(arr[-100:, j]))) <= 1e-9 * span


# --------------------------------------------------------------------------- motion


def test_is_a_backend() -> None:
    backend: Backend = make_backend("physics", make_level(), np.random.default_rng(0))
    assert isinstance(backend, PhysicsBackend)
    assert backend.physics_steps == 0 and backend.contacts == 0


def test_robot_at_rest_stays_at_rest() -> None:
    backend = make(make_level())
    start = backend.state()
    backend.advance(WheelSpeeds(0.0, 0.0), 2000)
    state = backend.state()
    assert state.pose == start.pose
    assert (state.twist.u, state.twist.v, state.twist.r) == (0.0, 0.0, 0.0)
    assert state.t == pytest.approx(2000 * backend.dt)
    assert backend.physics_steps == 2000


def test_straight_run_speed_is_belt_speed_minus_small_slip() -> None:
    level = make_level()
    spec = level.robot
    backend = make(level)
    backend.advance(WheelSpeeds(8.0, 8.0), 1500)
    state = backend.state()
    belt = spec.wheel_radius_m * 8.0
    assert state.wheels.left == pytest.approx(8.0, rel=1e-9)
    # Rolling resistance needs a slip of about (f_r / mu) v_eps.
    slip = belt - state.twist.u
    expected_slip = spec.rolling_resistance / spec.mu_long * spec.slip_epsilon_mps
    assert 0.0 < slip < 0.01 * belt
    assert slip == pytest.approx(expected_slip, rel=0.05)
    assert abs(state.twist.v) < 1e-12 and abs(state.twist.r) < 1e-12
    assert state.pose.y == pytest.approx(1.35, abs=1e-9)
    assert state.pose.x > 1.2 + 0.9 * belt * 2.5


def test_left_turn_has_positive_yaw_rate() -> None:
    backend = make(make_level())
    backend.advance(WheelSpeeds(4.0, 8.0), 1000)
    state = backend.state()
    assert state.twist.r > 0.0
    assert state.pose.theta > 0.0
    backend.reset(Pose(1.2, 1.35, 0.0))
    backend.advance(WheelSpeeds(8.0, 4.0), 1000)
    assert backend.state().twist.r < 0.0


def test_heading_is_unwrapped() -> None:
    backend = make(make_level())
    backend.advance(WheelSpeeds(-8.0, 8.0), 3000)  # spin in place for 6 s
    assert backend.state().pose.theta > 2.0 * math.pi


def test_command_is_clipped_to_wheel_saturation() -> None:
    level = make_level()
    backend = make(level)
    backend.advance(WheelSpeeds(100.0, -100.0), 1000)
    wmax = level.robot.max_wheel_speed_radps
    assert backend.state().wheels.left == pytest.approx(wmax)
    assert backend.state().wheels.right == pytest.approx(-wmax)
    with pytest.raises(ValueError):
        backend.advance(WheelSpeeds(math.nan, 0.0), 1)


def test_wheel_loop_is_the_first_order_lag() -> None:
    # With a speed loop that holds any load the belts follow the command's lag exactly
    # (the RP6's own loop: tests/test_physics_motors.py).
    level = make_level(robot=IDEAL_WHEELS)
    backend = make(level)
    backend.advance(WheelSpeeds(10.0, 5.0), 7)
    a = lag_factor(backend.dt, level.robot.wheel_time_constant_s)
    assert backend.state().wheels.left == pytest.approx(10.0 * (1.0 - (1.0 - a) ** 7))
    assert backend.state().wheels.right == pytest.approx(5.0 * (1.0 - (1.0 - a) ** 7))


def per_point_recipe(
    spec: RobotSpec, u: float, v: float, r: float, v_left: float, v_right: float
) -> tuple[float, float, float]:
    """The friction law written out contact by contact (force body frame, torque about
    the CoM), from the geometric centre's twist, with the documented functions."""
    layout = spec.contact_layout()
    eps = spec.slip_epsilon_mps
    fx = fy = tq = 0.0
    for x, y, side, load in zip(layout.x_m, layout.y_m, layout.side, layout.loads_n, strict=True):
        ux, uy = u - r * y, v + r * x
        kx, ky = contact_friction(
            ux - (v_left if side == 0 else v_right), uy, load, spec.mu_long, spec.mu_lat, eps
        )
        kx += rolling_resistance(ux, load, spec.rolling_resistance, eps)
        fx, fy = fx + kx, fy + ky
        tq += (x - spec.com_offset_x_m) * ky - (y - spec.com_offset_y_m) * kx
    return fx, fy, tq


@pytest.mark.parametrize(
    "robot",
    [
        {},
        {"com_offset_x_m": 0.012, "com_offset_y_m": -0.006},
        {"contacts_per_track": 3, "mu_lat": 0.5, "mu_long": 0.7},
    ],
)
@pytest.mark.parametrize("hz", [50.0, 500.0])
def test_steady_turn_feels_exactly_the_friction_law(robot: dict[str, Any], hz: float) -> None:
    # In a steady turn the implicit step applies the law's own friction, at any step,
    # and that friction is the centripetal force with no net torque.
    level = validate_level(
        {
            "name": "test",
            "start": {"x_m": 1.2, "y_m": 1.35},
            "trajectory": {"kind": "line", "start_m": [0.0, 0.0]},
            "arena": {"walls": False},
            "robot": robot,
            "timing": {"physics_hz": hz, "control_hz": 50.0},
        }
    )
    spec = level.robot
    backend = make(level)
    command = WheelSpeeds(9.0, 3.0)
    backend.advance(command, int(4 * hz))
    state = backend.state()
    expected = per_point_recipe(
        spec,
        *state.twist,
        spec.wheel_radius_m * state.wheels.left,
        spec.wheel_radius_m * state.wheels.right,
    )
    backend.advance(command, 1)
    fx, fy, tq = backend.last_wrench
    u, _v, r = state.twist
    vx_com = u - r * spec.com_offset_y_m  # the CoM's velocity along body x
    assert (fx, fy, tq) == pytest.approx(expected, abs=1e-9)
    # Centripetal m u r, to the O(r dt) of turning the velocity in finite steps.
    assert fy == pytest.approx(spec.mass_kg * r * vx_com, rel=1e-3)
    assert abs(tq) < 1e-9


def test_twist_is_that_of_the_geometric_centre() -> None:
    # With the CoM ahead of the centre, a spin about the CoM moves the centre sideways.
    level = make_level(robot={"com_offset_x_m": 0.02})
    backend = make(level)
    backend.advance(WheelSpeeds(-6.0, 6.0), 1500)
    before = backend.state()
    backend.advance(WheelSpeeds(-6.0, 6.0), 1)
    after = backend.state()
    # Finite-difference velocity of the pose point, rotated into the body frame.
    dx, dy = after.pose.x - before.pose.x, after.pose.y - before.pose.y
    theta = after.pose.theta
    u = (math.cos(theta) * dx + math.sin(theta) * dy) / backend.dt
    v = (-math.sin(theta) * dx + math.cos(theta) * dy) / backend.dt
    assert u == pytest.approx(after.twist.u, abs=2e-4)
    assert v == pytest.approx(after.twist.v, abs=2e-4)
    assert after.twist.v < -0.01  # v = -x_ICRv r with x_ICRv near the CoM


# --------------------------------------------------------------------------- walls


@pytest.mark.parametrize(
    ("start", "command"),
    [
        ((2.2, 1.35, 0.0), (10.0, 10.0)),  # head on
        ((2.2, 2.5, 45.0), (10.0, 10.0)),  # into the corner
        ((2.2, 1.35, 0.0), (10.0, 7.0)),  # grazing, turning along the wall
        ((0.3, 0.3, -135.0), (10.0, 10.0)),
        ((2.32, 1.35, 90.0), (-10.0, 10.0)),  # spinning against the wall
    ],
)
def test_full_speed_into_a_wall_is_safe(
    start: tuple[float, float, float], command: tuple[float, float]
) -> None:
    level = make_level(start=start)
    spec = level.robot
    backend = make(level)
    worst = -math.inf
    top = 0.0
    for _ in range(600):
        backend.advance(WheelSpeeds(*command), 5)
        state = backend.state()
        for x, y in footprint(state.pose, spec):
            worst = max(worst, x - level.arena.width_m, y - level.arena.height_m, -x, -y)
        top = max(top, math.hypot(state.twist.u, state.twist.v))
    assert worst < 1e-3  # no tunnelling: the footprint stays inside (within the slop)
    assert top <= spec.max_track_speed_mps * 1.01  # no explosion
    assert 0 < backend.contacts <= backend.physics_steps


def test_no_contacts_in_open_floor() -> None:
    backend = make(make_level())
    backend.advance(WheelSpeeds(6.0, 6.0), 1000)
    assert backend.contacts == 0


def test_walls_off_lets_the_robot_leave() -> None:
    backend = make(make_level(start=(2.2, 1.35, 0.0), walls=False))
    backend.advance(WheelSpeeds(10.0, 10.0), 1000)
    assert backend.state().pose.x > 2.4 + 0.1
    assert backend.contacts == 0


# --------------------------------------------------------------------------- stones


def straight_run(level: Level, steps: int = 3000) -> list[Pose]:
    backend = make(level)
    poses = []
    for _ in range(steps // 10):
        backend.advance(WheelSpeeds(8.0, 8.0), 10)
        poses.append(backend.state().pose)
    return poses


def test_bump_jolts_the_robot_off_its_path_and_it_carries_on() -> None:
    clear = straight_run(make_level(start=(0.5, 1.0, 0.0)))
    bump = {"kind": "bump", "x_m": 0.8, "y_m": 1.04, "radius_m": 0.02, "height_m": 0.005}
    level = make_level(start=(0.5, 1.0, 0.0), stones=[bump])
    jolted = straight_run(level)
    lateral = max(abs(p.y - 1.0) for p in jolted)
    heading = max(abs(p.theta) for p in jolted)
    # Coulomb friction holds the track against the jolt (it stays below mu N), so the
    # path moves only by the heading kick carried forward.
    assert 1e-5 < lateral < 0.01
    assert 1e-4 < heading < 0.05
    assert max(abs(p.y - 1.0) for p in clear) == 0.0
    # It carries on: same speed afterwards, and it has passed the bump.
    backend = make(level)
    backend.advance(WheelSpeeds(8.0, 8.0), 3000)
    state = backend.state()
    assert state.pose.x > 1.5
    assert state.twist.u == pytest.approx(make(level).spec.wheel_radius_m * 8.0, rel=0.01)
    assert backend.contacts == 0  # a bump is not a collision


def test_bump_push_is_mirror_symmetric() -> None:
    left = straight_run(
        make_level(start=(0.5, 1.0, 0.0), stones=[{"kind": "bump", "x_m": 0.8, "y_m": 1.045}])
    )
    right = straight_run(
        make_level(start=(0.5, 1.0, 0.0), stones=[{"kind": "bump", "x_m": 0.8, "y_m": 0.955}])
    )
    for a, b in zip(left, right, strict=True):
        assert a.y - 1.0 == pytest.approx(-(b.y - 1.0), abs=1e-12)
        assert a.theta == pytest.approx(-b.theta, abs=1e-12)


def test_bump_between_the_tracks_does_nothing() -> None:
    level = make_level(start=(0.5, 1.0, 0.0), stones=[{"kind": "bump", "x_m": 0.8, "y_m": 1.0}])
    poses = straight_run(level)
    assert max(abs(p.y - 1.0) for p in poses) == 0.0


@pytest.mark.parametrize("mass", [0.0, 20.0])
def test_immovable_or_heavy_rock_stops_the_robot(mass: float) -> None:
    rock = {"kind": "rock", "x_m": 1.0, "y_m": 1.0, "radius_m": 0.03, "mass_kg": mass}
    level = make_level(start=(0.5, 1.0, 0.0), stones=[rock])
    backend = make(level)
    backend.advance(WheelSpeeds(10.0, 10.0), 3000)
    state = backend.state()
    front = state.pose.x + 0.5 * level.robot.length_m
    assert front == pytest.approx(1.0 - 0.03, abs=1e-3)
    assert abs(state.twist.u) < 1e-3
    (pose,) = backend.rock_poses()
    assert math.hypot(pose.x - 1.0, pose.y - 1.0) < 1e-4
    assert 0 < backend.contacts < backend.physics_steps


def test_light_rock_is_pushed() -> None:
    rock = {"kind": "rock", "x_m": 1.0, "y_m": 1.0, "radius_m": 0.03, "mass_kg": 0.05}
    level = make_level(start=(0.5, 1.0, 0.0), stones=[rock])
    backend = make(level)
    backend.advance(WheelSpeeds(10.0, 10.0), 3000)
    (pose,) = backend.rock_poses()
    state = backend.state()
    assert pose.x > 1.3
    assert pose.x - state.pose.x == pytest.approx(0.5 * level.robot.length_m + 0.03, abs=2e-3)
    # The rock's ground friction, mu m g, slows the robot a little.
    assert 0.9 * level.robot.max_track_speed_mps < state.twist.u < level.robot.max_track_speed_mps
    # And it comes to rest once the robot stops pushing.
    backend.advance(WheelSpeeds(-10.0, -10.0), 500)
    rest = backend.rock_poses()[0]
    backend.advance(WheelSpeeds(-10.0, -10.0), 500)
    assert backend.rock_poses()[0] == rest


def test_rock_poses_follow_the_stone_order() -> None:
    stones = [
        {"kind": "rock", "x_m": 0.3, "y_m": 0.4},
        {"kind": "bump", "x_m": 0.6, "y_m": 0.4},
        {"kind": "rock", "x_m": 2.0, "y_m": 2.1, "mass_kg": 0.2},
    ]
    backend = make(make_level(stones=stones))
    assert backend.rock_poses() == [Pose(0.3, 0.4, 0.0), Pose(2.0, 2.1, 0.0)]


# --------------------------------------------------------------------------- determinism


def busy_level() -> Level:
    return make_level(
        start=(0.6, 1.0, 0.0),
        stones=[
            {"kind": "bump", "x_m": 0.85, "y_m": 1.045},
            {"kind": "rock", "x_m": 1.3, "y_m": 1.0, "mass_kg": 0.1},
            {"kind": "rock", "x_m": 2.0, "y_m": 1.3},
        ],
        robot={"com_offset_x_m": 0.01},
    )


def rollout(backend: PhysicsBackend) -> list[object]:
    out: list[object] = []
    for i in range(600):
        # Over the bump, into the light rock, then wandering.
        phase = 0.02 * max(0, i - 200)
        command = WheelSpeeds(10.0 * math.cos(phase), 10.0 * math.cos(0.7 * phase))
        backend.advance(command, 10)
        out.append((backend.state(), tuple(backend.rock_poses()), backend.contacts))
    return out


def test_identical_runs_are_bit_identical() -> None:
    first = rollout(make(busy_level()))
    second = rollout(make(busy_level()))
    assert first == second
    assert first[-1][2] > 0  # the run did touch something
    assert first[-1][1][0] != Pose(1.3, 1.0, 0.0)  # and pushed the light rock


def test_reset_repeats_the_run() -> None:
    backend = make(busy_level())
    first = rollout(backend)
    backend.reset(Pose(*busy_level().start_pose_rad))
    assert backend.physics_steps == 0 and backend.contacts == 0
    assert rollout(backend) == first
