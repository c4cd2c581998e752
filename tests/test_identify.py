"""ICR identification (sandbox.tools.identify) and the physics facts a skid-steer model must show.

Measured on the physics backend through the ICR fit of Martínez et al. 2005: track ICRs
outside the track lines in a turn, the four-contact closed form for chi, chi independent
of |mu| for isotropic Coulomb friction, and x_ICRv moving with the centre of mass.
"""

from __future__ import annotations

import json
from functools import cache
from typing import Any

import pytest

from sandbox.tools.identify import (
    IcrFit,
    Manoeuvre,
    fit_icr,
    fits_by_turn_direction,
    identify_icr,
    open_floor,
)
from sandbox.world.level import Level, validate_level
from sandbox.world.robot import GRAVITY


def make_level(**robot: Any) -> Level:
    return validate_level(
        {
            "name": "test",
            "start": {"x_m": 0.5, "y_m": 0.5},
            "trajectory": {"kind": "line", "start_m": [0.0, 0.0]},
            "stones": [{"kind": "rock", "x_m": 0.7, "y_m": 0.5}],
            "robot": robot,
        }
    )


@cache
def fit(**robot: Any) -> IcrFit:
    return identify_icr(make_level(**robot))


# Four contact points (two per track, at x = +-L/4) and pure Coulomb friction: the
# assumptions of the closed form (no rolling resistance).
FOUR_POINTS: dict[str, Any] = {"contacts_per_track": 2, "rolling_resistance": 0.0}


def closed_form_chi(level: Level) -> float:
    """Closed form for four contacts: chi = 1 + (mu_lat / mu_long) (2a / d)^2, a = L / 4."""
    spec = level.robot
    a = spec.track_contact_length_m / 4.0
    return 1.0 + spec.mu_lat / spec.mu_long * (2.0 * a / spec.track_gauge_m) ** 2


def single_icrs(m: Manoeuvre) -> tuple[float, float]:
    """y_ICRl, y_ICRr of one manoeuvre: the points moving with the belts."""
    return (
        (m.u_mps - m.belt_left_mps) / m.r_radps,
        (m.u_mps - m.belt_right_mps) / m.r_radps,
    )


# --------------------------------------------------------------------------- the fit


def synthetic(
    y_l: float, y_r: float, x_v: float, wheels: list[tuple[float, float]]
) -> list[Manoeuvre]:
    out = []
    for wl, wr in wheels:
        vl, vr = 0.025 * wl, 0.025 * wr
        r = (vr - vl) / (y_l - y_r)
        u = (vr * y_l - vl * y_r) / (y_l - y_r)
        out.append(Manoeuvre(wl, wr, vl, vr, u, -x_v * r, r, 0.0))
    return out


def test_fit_recovers_a_known_model() -> None:
    data = synthetic(0.07, -0.065, 0.004, [(10, 0), (-3, 8), (6, -6), (10, 10), (2, 9)])
    result = fit_icr(data, 0.095)
    assert result.y_icr_left_m == pytest.approx(0.07, rel=1e-12)
    assert result.y_icr_right_m == pytest.approx(-0.065, rel=1e-12)
    assert result.x_icr_v_m == pytest.approx(0.004, rel=1e-12)
    assert result.chi == pytest.approx(0.135 / 0.095, rel=1e-12)
    assert max(result.rms_u_mps, result.rms_v_mps, result.rms_r_radps) < 1e-15


def test_fit_needs_turning_manoeuvres() -> None:
    with pytest.raises(ValueError, match="turn"):
        fit_icr(synthetic(0.07, -0.07, 0.0, [(5, 5), (10, 10), (3, 4)])[:2], 0.095)


def test_fits_by_turn_direction_fit_each_direction_alone() -> None:
    """Left turns from one model, right turns from its mirror image: the joint fit
    averages them, the per-direction fits give each back exactly."""
    left = synthetic(0.062, -0.070, 0.002, [(2, 6), (4, 9)])
    right = [
        Manoeuvre(
            m.wheel_right_radps,
            m.wheel_left_radps,
            m.belt_right_mps,
            m.belt_left_mps,
            m.u_mps,
            -m.v_mps,
            -m.r_radps,
            0.0,
        )
        for m in left
    ]
    joint = fit_icr(left + right, 0.095)
    assert joint.y_icr_left_m == pytest.approx(-joint.y_icr_right_m, rel=1e-12)
    assert 0.062 < joint.y_icr_left_m < 0.070
    fits = fits_by_turn_direction(joint)
    assert (fits["left"].y_icr_left_m, fits["left"].y_icr_right_m) == pytest.approx(
        (0.062, -0.070), rel=1e-12
    )
    assert (fits["right"].y_icr_left_m, fits["right"].y_icr_right_m) == pytest.approx(
        (0.070, -0.062), rel=1e-12
    )
    assert fits["left"].x_icr_v_m == pytest.approx(0.002, rel=1e-12)
    only_left = fits_by_turn_direction(fit_icr(left, 0.095))
    assert list(only_left) == ["left"]


def test_identify_rejects_speeds_beyond_saturation() -> None:
    with pytest.raises(ValueError, match="W_max"):
        identify_icr(make_level(), speeds=[(11.0, 0.0), (0.0, 5.0)])


def test_open_floor_has_no_walls_or_stones() -> None:
    floor = open_floor(make_level())
    assert not floor.arena.walls and floor.stones == []
    assert floor.start.x_m == pytest.approx(0.5 * floor.arena.width_m)


def test_to_json() -> None:
    result = fit()
    data = result.to_json()
    for key in ("y_icr_left_m", "y_icr_right_m", "x_icr_v_m", "chi"):
        assert isinstance(data[key], float)
    assert len(data["manoeuvres"]) == len(result.manoeuvres)
    json.dumps(data)


def test_manoeuvres_reach_a_steady_state() -> None:
    for m in fit().manoeuvres:
        assert m.spread_radps < 1e-9


def test_custom_speeds() -> None:
    result = identify_icr(make_level(), speeds=[(10.0, 0.0), (0.0, 10.0), (5.0, -5.0)])
    assert len(result.manoeuvres) == 3
    assert result.chi == pytest.approx(fit().chi, rel=0.02)


# --------------------------------------------------------------------------- fact 1


@pytest.mark.parametrize("robot", [{}, FOUR_POINTS, {"com_offset_x_m": 0.01}])
def test_track_icrs_lie_outside_the_track_lines(robot: dict[str, Any]) -> None:
    c = make_level(**robot).robot.half_gauge_m
    result = fit(**robot)
    assert result.y_icr_left_m > c and result.y_icr_right_m < -c
    # Every manoeuvre with one track driving and the other braked or reversing.
    for m in result.manoeuvres:
        if m.wheel_left_radps * m.wheel_right_radps <= 0.0:
            y_l, y_r = single_icrs(m)
            assert y_l > c and y_r < -c


# --------------------------------------------------------------------------- fact 2


@pytest.mark.parametrize(
    "friction", [{"mu_long": 0.8, "mu_lat": 0.8}, {"mu_long": 0.4, "mu_lat": 0.8}]
)
def test_chi_matches_the_four_point_closed_form(friction: dict[str, float]) -> None:
    robot = FOUR_POINTS | friction
    expected = closed_form_chi(make_level(**robot))
    assert fit(**robot).chi == pytest.approx(expected, rel=0.02)


def test_chi_does_not_depend_on_mu_for_isotropic_friction() -> None:
    low = fit(**FOUR_POINTS, mu_long=0.3, mu_lat=0.3).chi
    high = fit(**FOUR_POINTS, mu_long=0.8, mu_lat=0.8).chi
    assert low == pytest.approx(high, rel=0.01)


def test_chi_does_not_depend_on_the_turn_radius() -> None:
    level = make_level(**FOUR_POINTS)
    d = level.robot.track_gauge_m
    chis = []
    for m in fit(**FOUR_POINTS).manoeuvres:
        y_l, y_r = single_icrs(m)
        chis.append((y_l - y_r) / d)
    assert max(chis) == pytest.approx(min(chis), rel=0.01)


# --------------------------------------------------------------------------- fact 3


def test_x_icr_v_is_zero_without_lateral_acceleration() -> None:
    for m in fit().manoeuvres:
        if m.wheel_left_radps == -m.wheel_right_radps:  # spinning in place
            assert abs(m.v_mps / m.r_radps) < 1e-6


def test_lateral_acceleration_shifts_x_icr_v_forward() -> None:
    spec = make_level().robot
    for m in fit().manoeuvres:
        lateral = abs(m.u_mps * m.r_radps)
        if lateral < 0.05:
            continue
        x_v = -m.v_mps / m.r_radps
        estimate = spec.track_contact_length_m * lateral / (2.0 * spec.mu_lat * GRAVITY)
        assert 0.5 * estimate < x_v < 2.0 * estimate


@pytest.mark.parametrize("offset", [0.005, 0.01, -0.01])
def test_x_icr_v_moves_toward_an_offset_centre_of_mass(offset: float) -> None:
    centred = fit().x_icr_v_m
    shifted = fit(com_offset_x_m=offset).x_icr_v_m
    assert (shifted - centred) * offset > 0.0
    assert abs(shifted - centred) > 0.5 * abs(offset)


# --------------------------------------------------------------------------- fact 4


@pytest.mark.parametrize("robot", [{}, {"com_offset_x_m": 0.01}])
def test_left_turn_sways_as_minus_x_icr_v_times_r(robot: dict[str, Any]) -> None:
    result = fit(**robot)
    half_length = 0.5 * make_level(**robot).robot.length_m
    assert result.x_icr_v_m > 0.0
    left_turns = [m for m in result.manoeuvres if m.belt_right_mps > m.belt_left_mps]
    assert len(left_turns) == len(result.manoeuvres) // 2
    for m in left_turns:
        assert m.r_radps > 0.0
        assert m.v_mps <= 0.0  # v = -x_ICRv r < 0
        assert m.v_mps - half_length * m.r_radps < 0.0  # the rear slides outward


def test_one_x_icr_v_predicts_the_sway_of_every_turn() -> None:
    result = fit(com_offset_x_m=0.01)
    for m in result.manoeuvres:
        predicted = -result.x_icr_v_m * m.r_radps
        assert m.v_mps == pytest.approx(predicted, rel=0.1)
