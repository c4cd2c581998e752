"""The track motors: torque-speed limit, belt load, wall regimes (docs/physics.md, Motors)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from sandbox.backends.physics import PhysicsBackend
from sandbox.backends.physics.friction import step_sums
from sandbox.backends.physics.motors import motor_constants, no_load_speed_radps, stall_force_n
from sandbox.world.level import Level, validate_level
from sandbox.world.robot import GRAVITY, RP6, RobotSpec
from sandbox.world.types import WheelSpeeds

HZ = 500.0


def make(
    robot: dict[str, Any], start: tuple[float, float, float] = (1.2, 1.35, 0.0)
) -> PhysicsBackend:
    level: Level = validate_level(
        {
            "name": "motors",
            "start": {"x_m": start[0], "y_m": start[1], "theta_deg": start[2]},
            "trajectory": {"kind": "line", "start_m": [0.0, 0.0]},
            "robot": robot,
            "timing": {"physics_hz": HZ},
        }
    )
    return PhysicsBackend(level, np.random.default_rng(0))


def motor_line(spec: RobotSpec, torque: float) -> float:
    """Wheel speed at full battery voltage for a wheel torque [N m]: eq. (M1) solved for W."""
    gain = (
        spec.gear_efficiency
        * spec.gear_ratio
        * spec.motor_torque_constant_nm_per_a
        / (spec.motor_resistance_ohm)
    )
    return (spec.battery_voltage_v - torque / gain) / (
        spec.motor_back_emf_v_s_per_rad * spec.gear_ratio
    )


def test_rp6_constants_follow_the_motor_equation() -> None:
    # Stall: eta G k_t V / (R_a R) = 0.6 * 120 * 0.005 * 7.2 / 5 / 0.025; no load V / (k_e G).
    assert stall_force_n(RP6) == pytest.approx(0.6 * 120 * 0.005 * 7.2 / 5.0 / 0.025)
    assert no_load_speed_radps(RP6) == pytest.approx(7.2 / (0.005 * 120))
    c = motor_constants(RP6, 1.0 / HZ)
    assert c.volts / c.emf == pytest.approx(no_load_speed_radps(RP6))
    # The motors are not the limit at the top wheel speed on free ground.
    assert no_load_speed_radps(RP6) > RP6.max_wheel_speed_radps


def test_lifted_robot_reaches_the_no_load_speed() -> None:
    # Next to no friction (a lifted robot): no belt load, so a command above the no-load
    # speed saturates the voltage and the wheel settles where the back-EMF equals V_b.
    backend = make(
        {"mu_long": 1e-9, "mu_lat": 1e-9, "rolling_resistance": 0.0, "max_wheel_speed_radps": 20.0}
    )
    backend.advance(WheelSpeeds(20.0, -20.0), int(HZ))
    wheels = backend.state().wheels
    expected = no_load_speed_radps(backend.spec)
    assert wheels.left == pytest.approx(expected, rel=1e-6)
    assert wheels.right == pytest.approx(-expected, rel=1e-6)


def test_free_running_wheels_follow_the_command_lag() -> None:
    # Below saturation the speed loop reproduces the first-order lag of the command.
    backend = make({"mu_long": 1e-9, "mu_lat": 1e-9, "rolling_resistance": 0.0})
    tau = backend.spec.wheel_time_constant_s
    backend.advance(WheelSpeeds(5.0, 5.0), round(tau * HZ))
    assert backend.state().wheels.left == pytest.approx(5.0 * (1.0 - math.exp(-1.0)), rel=0.02)


def _spin_speed(robot: dict[str, Any]) -> tuple[float, float, RobotSpec]:
    """Steady spin in place at the top command: measured left speed, its track's traction."""
    backend = make(robot)
    spec = backend.spec
    top = spec.max_wheel_speed_radps
    backend.advance(WheelSpeeds(-top, top), int(HZ))
    state = backend.state()
    eps2 = spec.slip_epsilon_mps**2
    r = spec.wheel_radius_m
    # The traction the ground puts on the left belt at this state (the friction law).
    sums = step_sums(
        state.twist.u,
        state.twist.v,
        state.twist.r,
        r * state.wheels.left,
        r * state.wheels.right,
        eps2,
        backend.contact_terms(),
        math.sqrt,
        0.0,
    )
    return state.wheels.left, -sums.belt_left, spec


def test_wheel_speed_drops_under_load_in_a_tight_turn() -> None:
    # 6.2 V: no-load 10.3 rad/s, so the top speed of 10 rad/s is reached without load,
    # but a spin in place loads each belt with up to mu_long m g / 2 = 1.96 N, which needs
    # 6.0 + 0.68 V: the voltage saturates and the wheel sits on the motor's line.
    robot = {"battery_voltage_v": 6.2}
    straight = make(robot)
    straight.advance(WheelSpeeds(10.0, 10.0), int(HZ))
    assert straight.state().wheels.left == pytest.approx(10.0, rel=1e-3)

    speed, traction, spec = _spin_speed(robot)
    assert -speed < 0.99 * spec.max_wheel_speed_radps
    # The measured speed is the motor's line at the measured load (traction < 0: the
    # left belt runs backwards, so the load torque R T opposes a negative speed).
    assert -speed == pytest.approx(motor_line(spec, -spec.wheel_radius_m * traction), rel=1e-3)
    full_slip = spec.mu_long * spec.mass_kg * GRAVITY / 2.0
    assert -traction <= full_slip


def test_rp6_holds_its_speed_in_a_spin() -> None:
    # At 7.2 V the full-slip load needs 6.0 + 0.68 V < 7.2 V: the loop holds the speed.
    speed, _traction, spec = _spin_speed({})
    assert speed == pytest.approx(-spec.max_wheel_speed_radps, rel=1e-3)


@pytest.mark.parametrize(
    "robot",
    [
        {},  # the RP6: stall force 20.7 N per track against 1.96 N of friction
        {"battery_voltage_v": 6.0},  # still slips, but on the motor's line
        {"motor_resistance_ohm": 100.0},  # stall force 1.04 N: stalls
        {"motor_resistance_ohm": 40.0, "mu_long": 0.3},  # 2.59 N against 0.74 N: slips
    ],
)
def test_pushing_a_wall_slips_or_stalls_as_the_parameters_imply(robot: dict[str, Any]) -> None:
    backend = make(robot, start=(2.2, 1.35, 0.0))  # nose 1 cm from the east wall
    spec = backend.spec
    top = spec.max_wheel_speed_radps
    backend.advance(WheelSpeeds(top, top), 2 * int(HZ))
    state = backend.state()
    assert backend.contacts > 0
    assert abs(state.twist.u) < 1e-3  # pinned against the wall
    per_track = spec.mu_long * spec.mass_kg * GRAVITY / 2.0
    stall = stall_force_n(spec)
    r = spec.wheel_radius_m
    if stall > per_track:
        # Slips: the belt runs at the command if the voltage allows, else on the line.
        expected = min(top, motor_line(spec, r * per_track))
        assert state.wheels.left == pytest.approx(expected, rel=2e-3)
        assert state.wheels.right == pytest.approx(expected, rel=2e-3)
    else:
        # Stalls: the belt creeps at the slip where friction carries the stall force,
        # s = v_eps q / sqrt(1 - q^2), q = F_stall / (mu_long N) (the regularised law).
        q = stall / per_track
        creep = spec.slip_epsilon_mps * q / math.sqrt(1.0 - q * q)
        assert r * state.wheels.left == pytest.approx(creep, rel=0.05)
        assert r * state.wheels.right == pytest.approx(creep, rel=0.05)


def test_motor_runs_repeat_bit_for_bit() -> None:
    runs = []
    for _ in range(2):
        backend = make({"battery_voltage_v": 6.2})
        backend.advance(WheelSpeeds(-10.0, 10.0), 200)
        backend.advance(WheelSpeeds(3.0, 9.0), 200)
        s = backend.state()
        runs.append((s.pose, s.wheels))
    assert runs[0] == runs[1]
