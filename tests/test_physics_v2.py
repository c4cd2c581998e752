"""Physics checks with independent expected values: loads, emergent chi, terrain, bumps."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from sandbox.backends.physics import PhysicsBackend
from sandbox.tools.identify import identify_icr, speed_manoeuvres
from sandbox.world.errors import LevelError
from sandbox.world.level import Level, validate_level
from sandbox.world.robot import GRAVITY, RobotSpec
from sandbox.world.types import WheelSpeeds


def level_with(robot: dict[str, Any] | None = None, **extra: Any) -> Level:
    raw: dict[str, Any] = {
        "name": "test",
        "start": {"x_m": 1.2, "y_m": 1.35},
        "trajectory": {"kind": "line", "start_m": [0.0, 0.0]},
        "robot": robot or {},
    }
    raw.update(extra)
    return validate_level(raw)


# ------------------------------------------------------------------------------ loads


@pytest.mark.parametrize(
    ("n", "com"),
    [
        (4, (0.0, 0.0)),
        (4, (0.03, 0.0)),
        (4, (0.037, 0.047)),
        (8, (-0.04, -0.02)),
        (32, (0.048, 0.0)),
        (1, (0.0, 0.03)),
        (2, (0.02, -0.04)),
    ],
)
def test_loads_carry_the_weight_for_any_centre_of_mass_inside_the_support(
    n: int, com: tuple[float, float]
) -> None:
    spec = RobotSpec(contacts_per_track=n, com_offset_x_m=com[0], com_offset_y_m=com[1])
    layout = spec.contact_layout()
    loads = layout.loads_n
    weight = spec.mass_kg * GRAVITY
    # Statics: the loads carry the weight and its moments about the geometric centre.
    assert np.all(np.isfinite(loads)) and np.all(loads >= 0.0)
    assert float(loads.sum()) == pytest.approx(weight, rel=1e-12)
    assert float(loads @ layout.x_m) == pytest.approx(weight * com[0], abs=1e-12)
    assert float(loads @ layout.y_m) == pytest.approx(weight * com[1], abs=1e-12)


def test_a_far_centre_of_mass_lifts_the_rear_contacts_off() -> None:
    layout = RobotSpec(com_offset_x_m=0.035).contact_layout()
    # The linear pressure would pull at the rear: those contacts carry nothing instead.
    assert layout.loads_n[0] == 0.0 and layout.loads_n[4] == 0.0
    assert np.all(layout.loads_n[2:4] > 0.0)


@pytest.mark.parametrize(
    ("robot", "key"),
    [
        ({"com_offset_x_m": 0.04}, "robot.com_offset_x_m"),  # outermost contact 37.5 mm
        ({"com_offset_y_m": -0.05}, "robot.com_offset_y_m"),  # tracks at +-47.5 mm
        ({"contacts_per_track": 1, "com_offset_x_m": 0.001}, "robot.com_offset_x_m"),
    ],
)
def test_a_centre_of_mass_the_contacts_cannot_carry_is_a_level_error(
    robot: dict[str, Any], key: str
) -> None:
    with pytest.raises(LevelError) as info:
        level_with(robot)
    assert info.value.key == key


# ------------------------------------------------------------------- emergent kinematics


@pytest.mark.parametrize("ratio", [0.5, 1.0, 2.0, 3.0])
@pytest.mark.parametrize("mu", [0.3, 0.8, 1.2])
def test_chi_of_a_four_contact_robot_is_the_coulomb_quasi_static_value(
    ratio: float, mu: float
) -> None:
    # Two contacts per track at x = +-a (a = L/4): the quasi-static Coulomb solution is
    # chi = 1 + (mu_lat / mu_long)(2a / d)^2, whatever |mu| is. At a fifth of the top
    # speed the inertial load of the turn is negligible.
    robot = {
        "contacts_per_track": 2,
        "rolling_resistance": 0.0,
        "mu_long": mu,
        "mu_lat": mu * ratio,
    }
    level = level_with(robot)
    spec = level.robot
    fit = identify_icr(level, speed_manoeuvres(spec, 0.05, [0.2, 0.5]))
    a, d = spec.track_contact_length_m / 4.0, spec.track_gauge_m
    assert fit.chi == pytest.approx(1.0 + ratio * (2.0 * a / d) ** 2, rel=0.01)


def test_chi_of_the_rp6_does_not_depend_on_speed() -> None:
    # Coulomb friction has no speed in it: the same chi at the top speed and a fifth of it.
    level = level_with()
    top = level.robot.max_track_speed_mps
    fast = identify_icr(level, speed_manoeuvres(level.robot, top, [0.5, 1.0]))
    slow = identify_icr(level, speed_manoeuvres(level.robot, top / 5.0, [0.5, 1.0]))
    assert fast.chi == pytest.approx(slow.chi, rel=0.02)
    assert fast.chi > 1.0  # the effective gauge is wider than the real one


def test_the_sway_sign_follows_the_centre_of_mass() -> None:
    # v = -x_ICRv r with the body's ICR near the centre of mass: a CoM ahead of the
    # centre puts x_ICRv ahead too.
    level = level_with({"com_offset_x_m": 0.01})
    fit = identify_icr(level, speed_manoeuvres(level.robot, 0.1, [0.5, 1.0]))
    assert 0.005 < fit.x_icr_v_m < 0.015


# ---------------------------------------------------------------------------- terrain


def test_a_contact_on_a_patch_feels_the_patch_friction() -> None:
    ice = {
        "points_m": [[1.0, 1.0], [1.4, 1.0], [1.4, 1.7], [1.0, 1.7]],
        "mu_long": 0.1,
        "mu_lat": 0.05,
        "rolling_resistance": 0.0,
    }
    # The robot's centre at x = 1.2: its front contacts (x > 0) stand on a patch that
    # covers x >= 1.2 only.
    half = {
        "points_m": [[1.2, 1.0], [1.6, 1.0], [1.6, 1.7], [1.2, 1.7]],
        "mu_long": 0.1,
        "mu_lat": 0.05,
    }
    for patch, on in ((ice, [True] * 8), (half, [False, False, True, True] * 2)):
        backend = PhysicsBackend(level_with(terrain=[patch]), np.random.default_rng(0))
        spec, loads = backend.spec, backend.spec.contact_layout().loads_n
        terms = backend.contact_terms()
        for term, load, here in zip(terms, loads, on, strict=True):
            mu_long, mu_lat = (0.1, 0.05) if here else (spec.mu_long, spec.mu_lat)
            assert term.n_mu_long == pytest.approx(load * mu_long, rel=1e-12)
            assert term.n_mu_lat == pytest.approx(load * mu_lat, rel=1e-12)


def test_on_ice_a_sliding_robot_slows_at_the_patch_friction() -> None:
    # Belts stopped, the robot sliding at 0.2 m/s: Coulomb deceleration mu g. On ice
    # (mu 0.1) it slides about 0.2^2 / (2 mu g) = 2 cm, on the robot's floor 2.5 mm.
    ice = {
        "points_m": [[0.5, 0.5], [2.0, 0.5], [2.0, 2.0], [0.5, 2.0]],
        "mu_long": 0.1,
        "mu_lat": 0.1,
        "rolling_resistance": 0.0,
    }
    slides = []
    for terrain in ([], [ice]):
        level = level_with(
            {"rolling_resistance": 0.0, "wheel_time_constant_s": 0.0},
            terrain=terrain,
            timing={"physics_hz": 1000.0},
        )
        backend = PhysicsBackend(level, np.random.default_rng(0))
        backend._body.velocity = (0.2, 0.0)
        backend.advance(WheelSpeeds(0.0, 0.0), 1000)
        assert abs(backend.state().twist.u) < 1e-9
        slides.append(backend.state().pose.x - 1.2)
    floor, on_ice = slides
    assert floor == pytest.approx(0.04 / (2 * 0.8 * GRAVITY), rel=0.05)
    assert on_ice == pytest.approx(0.04 / (2 * 0.1 * GRAVITY), rel=0.05)


# ------------------------------------------------------------------------------ bumps


def bump_crossing(n: int, robot: dict[str, Any] | None = None) -> tuple[float, float]:
    """Largest heading change [rad] and final speed [m/s] driving over a bump."""
    level = level_with(
        {"contacts_per_track": n, **(robot or {})},
        start={"x_m": 0.5, "y_m": 1.0},
        stones=[{"kind": "bump", "x_m": 0.8, "y_m": 1.04}],
        timing={"physics_hz": 500.0},
    )
    backend = PhysicsBackend(level, np.random.default_rng(0))
    worst = 0.0
    for _ in range(300):
        backend.advance(WheelSpeeds(8.0, 8.0), 10)
        worst = max(worst, abs(backend.state().pose.theta))
    state = backend.state()
    assert state.pose.x > 1.0  # it has crossed
    return worst, math.hypot(state.twist.u, state.twist.v)


def test_the_heading_kick_of_a_bump_converges_in_the_contacts() -> None:
    kicks = {n: bump_crossing(n)[0] for n in (8, 32)}
    assert kicks[8] > 1e-5
    assert abs(kicks[8] - kicks[32]) < 0.1 * kicks[32]


def test_a_bump_gives_back_the_energy_it_takes_without_friction() -> None:
    # Near-zero friction: the jolt is the gradient of the lift's potential, so the robot
    # leaves the bumps as fast as it came (the friction costs next to nothing: 3 s at
    # mu g = 1e-5 m/s^2). One bump under each track: no net torque.
    slick = {"mu_long": 1e-6, "mu_lat": 1e-6, "rolling_resistance": 0.0}
    # 1 mm high: the lift's potential, (W_l + W_r) h = 4.9 mJ, is below the robot's
    # kinetic energy, 10 mJ, so it gets over them (a higher pair would throw it back).
    bumps = [
        {"kind": "bump", "x_m": 0.8, "y_m": y, "height_m": 0.001, "friction_scale": 1.0}
        for y in (1.04, 0.96)
    ]
    level = level_with(
        slick, start={"x_m": 0.5, "y_m": 1.0}, stones=bumps, timing={"physics_hz": 500.0}
    )
    flat = level.model_copy(update={"stones": []})
    speeds = []
    for lv in (level, flat):
        backend = PhysicsBackend(lv, np.random.default_rng(0))
        backend._body.velocity = (0.2, 0.0)
        backend.advance(WheelSpeeds(0.0, 0.0), 1500)  # 3 s: just past the bumps
        twist = backend.state().twist
        assert backend.state().pose.x > 0.8 + 0.05 + 0.02 + 0.05  # tracks clear of them
        # Kinetic energy, with the yaw's (zero by symmetry, to round-off).
        spec = backend.spec
        speeds.append(
            math.sqrt(twist.u**2 + twist.v**2 + spec.moment_of_inertia / spec.mass_kg * twist.r**2)
        )
    bumped, smooth = speeds
    assert (bumped / smooth) ** 2 == pytest.approx(1.0, abs=0.01)  # kinetic energy, 1 %
