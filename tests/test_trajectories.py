"""Reference trajectories: analytic checks, finite differences and contract tests."""

from __future__ import annotations

import dataclasses
import math
import types

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from sandbox.world.errors import UnknownNameError
from sandbox.world.level import (
    CircleTrajectory,
    FigureEightTrajectory,
    LineTrajectory,
    SplineTrajectory,
)
from sandbox.world.trajectories import (
    CircleReference,
    FigureEightReference,
    LineReference,
    SplineReference,
    Trajectory,
    make_trajectory,
    sample_path,
)
from sandbox.world.types import ReferenceSample

OPEN_WAYPOINTS = [(0.3, 0.3), (1.0, 0.5), (1.8, 1.2), (1.5, 2.2), (0.6, 2.0)]
CLOSED_WAYPOINTS = [(0.3, 0.3), (1.8, 0.5), (2.0, 2.2), (0.5, 2.0)]  # counter-clockwise

SPECS = {
    "line": LineTrajectory(kind="line", start_m=(0.2, 0.3), heading_deg=30.0, speed_mps=0.2),
    "line_back": LineTrajectory(kind="line", start_m=(2.0, 2.0), heading_deg=200.0),
    "circle": CircleTrajectory(kind="circle", center_m=(1.2, 1.35), radius_m=0.8, speed_mps=0.1),
    "circle_cw": CircleTrajectory(
        kind="circle",
        center_m=(1.2, 1.35),
        radius_m=0.5,
        speed_mps=0.3,
        counter_clockwise=False,
        phase_deg=90.0,
        start_time_s=2.0,
    ),
    "figure_eight": FigureEightTrajectory(
        kind="figure_eight", center_m=(1.2, 1.35), width_m=2.0, height_m=1.0, speed_mps=0.2
    ),
    "figure_eight_tall": FigureEightTrajectory(
        kind="figure_eight",
        center_m=(1.2, 1.35),
        width_m=0.6,
        height_m=2.2,
        speed_mps=0.3,
        start_time_s=1.5,
    ),
    "spline_open": SplineTrajectory(kind="spline", waypoints_m=OPEN_WAYPOINTS, speed_mps=0.2),
    "spline_closed": SplineTrajectory(
        kind="spline", waypoints_m=CLOSED_WAYPOINTS, closed=True, speed_mps=0.25, start_time_s=1.0
    ),
    "spline_closed_cw": SplineTrajectory(
        kind="spline", waypoints_m=CLOSED_WAYPOINTS[::-1], closed=True, speed_mps=0.3
    ),
}
CONSTANT_SPEED = [name for name in SPECS if not name.startswith("figure_eight")]
T_END = 120.0  # [s] several laps of every looping trajectory
H = 1e-4  # [s] finite-difference step


def traj(name: str) -> Trajectory:
    return make_trajectory(SPECS[name])


def smooth_times(name: str, n: int = 1500) -> np.ndarray:
    """Times away from the start step at t0 and, for an open spline, its end step."""
    tr = traj(name)
    t0 = SPECS[name].start_time_s
    t_stop = T_END
    if isinstance(tr, SplineReference) and not tr.spec.closed:
        t_stop = t0 + tr.duration_s
    return np.linspace(t0 + 10 * H, t_stop - 10 * H, n)


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


# --------------------------------------------------------------------------- derivatives


@pytest.mark.parametrize("name", SPECS)
def test_first_derivatives_match_finite_differences(name: str) -> None:
    tr = traj(name)
    for t in smooth_times(name):
        s, p, m = tr.sample(t), tr.sample(t + H), tr.sample(t - H)
        assert (p.x - m.x) / (2 * H) == pytest.approx(s.dx, abs=1e-8)
        assert (p.y - m.y) / (2 * H) == pytest.approx(s.dy, abs=1e-8)


@pytest.mark.parametrize("name", SPECS)
def test_second_derivatives_match_finite_differences(name: str) -> None:
    tr = traj(name)
    for t in smooth_times(name):
        s, p, m = tr.sample(t), tr.sample(t + H), tr.sample(t - H)
        # A spline is only C2: its third derivative jumps at the knots, O(H) error there.
        assert (p.dx - m.dx) / (2 * H) == pytest.approx(s.ddx, abs=1e-7)
        assert (p.dy - m.dy) / (2 * H) == pytest.approx(s.ddy, abs=1e-7)


@pytest.mark.parametrize("name", SPECS)
def test_u_d_r_d_du_d_follow_eq_10_11(name: str) -> None:
    tr = traj(name)
    for t in smooth_times(name, 500):
        s = tr.sample(t)
        speed_sq = s.dx**2 + s.dy**2
        assert s.u_d == pytest.approx(math.sqrt(speed_sq), rel=1e-12)  # eq. (10)
        assert s.r_d == pytest.approx(
            (s.ddy * s.dx - s.ddx * s.dy) / speed_sq, rel=1e-9, abs=1e-12
        )  # eq. (11)
        assert s.du_d == pytest.approx((s.dx * s.ddx + s.dy * s.ddy) / s.u_d, abs=1e-12)
        assert s.v_d == 0.0
        p, m = tr.sample(t + H), tr.sample(t - H)
        assert (p.u_d - m.u_d) / (2 * H) == pytest.approx(s.du_d, abs=1e-8)
        assert (p.theta - m.theta) / (2 * H) == pytest.approx(s.r_d, rel=1e-6, abs=1e-7)


# --------------------------------------------------------------------------- heading


@pytest.mark.parametrize("name", SPECS)
def test_theta_is_the_tangent_heading(name: str) -> None:
    tr = traj(name)
    for t in np.linspace(SPECS[name].start_time_s, T_END, 700):
        s = tr.sample(t)
        if s.u_d > 0.0:
            assert wrap(s.theta - math.atan2(s.dy, s.dx)) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("name", SPECS)
def test_theta_is_the_integral_of_r_d_and_continuous(name: str) -> None:
    tr = traj(name)
    ts = smooth_times(name, 120_001)
    samples = [tr.sample(t) for t in ts]
    theta = np.array([s.theta for s in samples])
    r_d = np.array([s.r_d for s in samples])
    dt = ts[1] - ts[0]
    steps = np.abs(np.diff(theta))
    assert steps.max() <= np.abs(r_d).max() * dt * 1.01 + 1e-12, "theta jumps"
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (r_d[1:] + r_d[:-1]) * dt)])
    np.testing.assert_allclose(theta - theta[0], integral, atol=1e-5)
    # across the start step at t0 too: theta is continuous, r_d is zero before t0
    t0 = SPECS[name].start_time_s
    assert tr.sample(t0 + 1e-9).theta == pytest.approx(tr.sample(t0 - 1e-9).theta, abs=1e-8)


def test_circle_heading_unwraps_over_ten_laps() -> None:
    tr = make_trajectory(SPECS["circle"])
    assert isinstance(tr, CircleReference)
    start = tr.sample(0.0).theta
    assert start == pytest.approx(0.0)  # phase -90 deg, counter-clockwise: heading +x
    assert tr.sample(10 * tr.period_s).theta - start == pytest.approx(20 * math.pi, rel=1e-12)
    cw = make_trajectory(SPECS["circle_cw"])
    assert isinstance(cw, CircleReference)
    t0 = cw.spec.start_time_s
    assert cw.sample(t0 + 10 * cw.period_s).theta - cw.sample(t0).theta == pytest.approx(
        -20 * math.pi, rel=1e-12
    )


def test_initial_heading_is_atan2_of_the_initial_tangent() -> None:
    for spec in SPECS.values():
        s = make_trajectory(spec).sample(spec.start_time_s)
        assert -math.pi < s.theta <= math.pi
        assert s.theta == pytest.approx(math.atan2(s.dy, s.dx), abs=1e-12)


# --------------------------------------------------------------------------- speed


@pytest.mark.parametrize("name", CONSTANT_SPEED)
def test_constant_speed(name: str) -> None:
    tr, speed = traj(name), SPECS[name].speed_mps
    for t in smooth_times(name, 2000):
        s = tr.sample(t)
        assert s.u_d == pytest.approx(speed, rel=1e-6)
        assert math.hypot(s.dx, s.dy) == pytest.approx(speed, rel=1e-6)
        assert s.du_d == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("name", CONSTANT_SPEED)
def test_distance_travelled_is_speed_times_time(name: str) -> None:
    """Position, not only velocity, moves at the speed: the arc-length inversion is exact."""
    tr, spec = traj(name), SPECS[name]
    span = min(20.0, getattr(tr, "duration_s", 20.0))  # an open spline stops at its end
    ts = np.linspace(spec.start_time_s, spec.start_time_s + span, 20_001)
    path = np.array([(tr.sample(t).x, tr.sample(t).y) for t in ts])
    travelled = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    assert travelled == pytest.approx(spec.speed_mps * span, rel=1e-6)


# --------------------------------------------------------------------------- line and circle


def test_line_is_analytic() -> None:
    spec = SPECS["line"]
    assert isinstance(spec, LineTrajectory)
    tr = make_trajectory(spec)
    h = math.radians(spec.heading_deg)
    for t in (0.0, 1.0, 7.5, 100.0):
        s = tr.sample(t)
        assert s.x == pytest.approx(spec.start_m[0] + spec.speed_mps * t * math.cos(h))
        assert s.y == pytest.approx(spec.start_m[1] + spec.speed_mps * t * math.sin(h))
        assert s.theta == pytest.approx(h)
        assert (s.ddx, s.ddy, s.r_d, s.du_d) == (0.0, 0.0, 0.0, 0.0)
    # heading 200 deg is reported in (-pi, pi]
    assert make_trajectory(SPECS["line_back"]).sample(3.0).theta == pytest.approx(
        math.radians(-160.0)
    )


@given(
    radius=st.floats(0.05, 2.0),
    speed=st.floats(0.01, 2.0),
    phase=st.floats(-720.0, 720.0),
    ccw=st.booleans(),
    t=st.floats(0.0, 1000.0),
)
def test_circle_properties(radius: float, speed: float, phase: float, ccw: bool, t: float) -> None:
    spec = CircleTrajectory(
        kind="circle",
        center_m=(1.0, 2.0),
        radius_m=radius,
        speed_mps=speed,
        counter_clockwise=ccw,
        phase_deg=phase,
    )
    tr = make_trajectory(spec)
    start = tr.sample(0.0)
    assert start.x == pytest.approx(1.0 + radius * math.cos(math.radians(phase)), abs=1e-12)
    assert start.y == pytest.approx(2.0 + radius * math.sin(math.radians(phase)), abs=1e-12)
    s = tr.sample(t)
    assert math.hypot(s.x - 1.0, s.y - 2.0) == pytest.approx(radius, rel=1e-12)
    assert s.r_d == pytest.approx((1 if ccw else -1) * speed / radius, rel=1e-9)
    assert s.u_d == pytest.approx(speed, rel=1e-12)
    assert s.theta - start.theta == pytest.approx(s.r_d * t, rel=1e-9, abs=1e-9)


# --------------------------------------------------------------------------- figure-eight


@settings(suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(
    width=st.floats(0.1, 3.0),
    height=st.floats(0.1, 3.0),
    speed=st.floats(0.02, 1.5),
)
def test_figure_eight_mean_speed_and_extents(width: float, height: float, speed: float) -> None:
    spec = FigureEightTrajectory(
        kind="figure_eight", center_m=(1.2, 1.35), width_m=width, height_m=height, speed_mps=speed
    )
    tr = make_trajectory(spec)
    assert isinstance(tr, FigureEightReference)
    ts = np.linspace(0.0, tr.period_s, 4001)
    samples = [tr.sample(t) for t in ts]
    u = np.array([s.u_d for s in samples])
    mean_speed = float(np.sum(0.5 * (u[1:] + u[:-1]))) * (ts[1] - ts[0]) / tr.period_s
    assert mean_speed == pytest.approx(speed, rel=1e-3)
    xs, ys = np.array([s.x for s in samples]), np.array([s.y for s in samples])
    assert xs.max() - xs.min() == pytest.approx(width, rel=1e-4)
    assert ys.max() - ys.min() == pytest.approx(height, rel=1e-4)
    assert (xs.max() + xs.min()) / 2 == pytest.approx(1.2)
    assert (ys.max() + ys.min()) / 2 == pytest.approx(1.35)
    # after a period it is back at the crossing with the same heading (turning number 0)
    end = tr.sample(tr.period_s)
    assert (end.x, end.y) == pytest.approx((1.2, 1.35), abs=1e-9)
    assert end.theta == pytest.approx(samples[0].theta, abs=1e-9)


def test_figure_eight_lap_length_matches_quadrature() -> None:
    tr = make_trajectory(SPECS["figure_eight"])
    assert isinstance(tr, FigureEightReference)
    w, h = tr.spec.width_m, tr.spec.height_m
    length, _ = quad(
        lambda p: math.hypot(0.5 * w * math.cos(p), h * math.cos(2 * p)),
        0,
        2 * math.pi,
        epsabs=1e-13,
        epsrel=1e-13,
        limit=200,
    )
    assert tr.lap_length_m == pytest.approx(length, rel=1e-10)


# --------------------------------------------------------------------------- start time


@pytest.mark.parametrize("name", SPECS)
def test_waits_at_the_start_until_start_time(name: str) -> None:
    base = SPECS[name]
    spec = base.model_copy(update={"start_time_s": 3.0})
    tr = make_trajectory(spec)
    first = tr.sample(3.0)
    for t in (0.0, 1.0, 2.999999):
        s = tr.sample(t)
        assert s.t == t
        assert (s.x, s.y) == pytest.approx((first.x, first.y), abs=1e-12)
        assert s.theta == pytest.approx(first.theta, abs=1e-12)
        assert (s.dx, s.dy, s.ddx, s.ddy, s.u_d, s.v_d, s.r_d, s.du_d) == (0.0,) * 8
    assert first.u_d > 0.0  # it moves from t0 on: the velocity steps there
    # the same path as without the wait, shifted by 3 s
    moved = make_trajectory(base.model_copy(update={"start_time_s": 0.0})).sample(5.0)
    later = tr.sample(8.0)
    assert (later.x, later.y, later.theta) == pytest.approx((moved.x, moved.y, moved.theta))


# --------------------------------------------------------------------------- spline


def test_closed_spline_is_periodic_and_c2_at_the_seam() -> None:
    tr = make_trajectory(SPECS["spline_closed"])
    assert isinstance(tr, SplineReference)
    t0, period = tr.spec.start_time_s, tr.duration_s
    assert period == pytest.approx(tr.length_m / tr.spec.speed_mps)
    start = tr.sample(t0)
    assert (start.x, start.y) == pytest.approx(CLOSED_WAYPOINTS[0], abs=1e-12)
    assert tr.turning_per_lap_rad == pytest.approx(2 * math.pi)
    for laps in (1, 2, 7):
        s = tr.sample(t0 + laps * period)
        assert (s.x, s.y) == pytest.approx((start.x, start.y), abs=1e-9)
        assert (s.dx, s.dy, s.ddx, s.ddy) == pytest.approx(
            (start.dx, start.dy, start.ddx, start.ddy), abs=1e-9
        )
        assert s.theta - start.theta == pytest.approx(2 * math.pi * laps, abs=1e-9)
    eps = 1e-7
    before, after = tr.sample(t0 + period - eps), tr.sample(t0 + period + eps)
    for field in ("x", "y", "dx", "dy", "ddx", "ddy", "r_d"):
        assert getattr(after, field) == pytest.approx(getattr(before, field), abs=1e-6), field
    assert after.theta - before.theta == pytest.approx(0.0, abs=1e-6)


def test_clockwise_closed_spline_turns_minus_two_pi_per_lap() -> None:
    tr = make_trajectory(SPECS["spline_closed_cw"])
    assert isinstance(tr, SplineReference)
    assert tr.turning_per_lap_rad == pytest.approx(-2 * math.pi)
    assert tr.sample(3 * tr.duration_s).theta - tr.sample(0.0).theta == pytest.approx(
        -6 * math.pi, abs=1e-9
    )


def test_open_spline_holds_at_its_end() -> None:
    tr = make_trajectory(SPECS["spline_open"])
    assert isinstance(tr, SplineReference)
    end = tr.sample(tr.duration_s)
    assert (end.x, end.y) == pytest.approx(OPEN_WAYPOINTS[-1], abs=1e-9)
    assert end.u_d == pytest.approx(tr.spec.speed_mps)
    for t in (tr.duration_s + 1e-6, tr.duration_s + 10.0, 1e6):
        s = tr.sample(t)
        assert (s.x, s.y) == OPEN_WAYPOINTS[-1]
        assert s.theta == pytest.approx(end.theta, abs=1e-9)
        assert (s.dx, s.dy, s.ddx, s.ddy, s.u_d, s.r_d, s.du_d) == (0.0,) * 7


@pytest.mark.parametrize("name", ["spline_open", "spline_closed"])
def test_spline_passes_through_its_waypoints(name: str) -> None:
    tr = make_trajectory(SPECS[name])
    assert isinstance(tr, SplineReference)
    t0 = tr.spec.start_time_s
    path = sample_path(tr, t0 + tr.duration_s, 20_001)
    for point in tr.spec.waypoints_m:
        gap = np.hypot(path[:, 0] - point[0], path[:, 1] - point[1]).min()
        assert gap < tr.length_m / 20_000


@pytest.mark.parametrize("name", ["spline_open", "spline_closed"])
def test_spline_arc_length_matches_an_independent_quadrature(name: str) -> None:
    """Length and s -> sigma agree with scipy's CubicSpline + quad + brentq."""
    tr = make_trajectory(SPECS[name])
    assert isinstance(tr, SplineReference)
    points = np.array(tr.spec.waypoints_m + (tr.spec.waypoints_m[:1] if tr.spec.closed else []))
    knots = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    spline = CubicSpline(knots, points, bc_type="periodic" if tr.spec.closed else "natural")
    deriv = spline.derivative()

    def arc(sigma: float) -> float:
        inner = [k for k in knots[1:-1] if k < sigma]
        value, _ = quad(lambda q: float(np.hypot(*deriv(q))), 0.0, sigma, points=inner or None,
                        limit=200, epsabs=1e-13, epsrel=1e-13)  # fmt: skip
        return float(value)

    assert tr.length_m == pytest.approx(arc(float(knots[-1])), rel=1e-12)
    t0 = tr.spec.start_time_s
    for t in np.linspace(t0 + 0.3, t0 + tr.duration_s - 0.3, 9):
        s = tr.spec.speed_mps * (t - t0)
        sigma = brentq(lambda q, s=s: arc(q) - s, 0.0, float(knots[-1]), xtol=1e-14)
        ref = tr.sample(t)
        assert (ref.x, ref.y) == pytest.approx(tuple(spline(sigma)), abs=1e-10)


@pytest.mark.parametrize(
    ("waypoints", "closed", "match"),
    [
        ([(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (2.0, 1.0)], False, "waypoints 1 and 2 coincide"),
        ([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 0.0)], True, "do not repeat it"),
        ([(0.0, 0.0), (1.0, 0.0)], True, "at least 3 waypoints"),
        ([(0.0, 0.0), (math.nan, 0.0), (1.0, 1.0)], False, "finite"),
        ([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)], True, "cusp"),  # a closed loop on a line
    ],
)
def test_spline_rejects_degenerate_waypoints(
    waypoints: list[tuple[float, float]], closed: bool, match: str
) -> None:
    # built without validation: the level schema refuses a NaN itself, the builder too
    spec = SplineTrajectory.model_construct(kind="spline", waypoints_m=waypoints, closed=closed)
    with pytest.raises(ValueError, match=match):
        make_trajectory(spec)


def test_two_waypoint_spline_is_a_straight_line() -> None:
    tr = make_trajectory(
        SplineTrajectory(kind="spline", waypoints_m=[(0.0, 0.0), (3.0, 4.0)], speed_mps=0.5)
    )
    s = tr.sample(4.0)
    assert (s.x, s.y) == pytest.approx((1.2, 1.6), abs=1e-12)
    assert s.theta == pytest.approx(math.atan2(4.0, 3.0))
    assert s.r_d == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    points=st.lists(st.tuples(st.floats(0.0, 2.4), st.floats(0.0, 2.7)), min_size=3, max_size=7),
    closed=st.booleans(),
)
def test_random_splines_are_rejected_or_consistent(
    points: list[tuple[float, float]], closed: bool
) -> None:
    spec = SplineTrajectory(kind="spline", waypoints_m=points, closed=closed, speed_mps=0.2)
    try:
        tr = make_trajectory(spec)
    except ValueError:
        return
    assert isinstance(tr, SplineReference)
    assume(tr.length_m > 0.05)
    h = 1e-5
    for t in np.linspace(10 * h, tr.duration_s - 10 * h, 60):
        s, p, m = tr.sample(t), tr.sample(t + h), tr.sample(t - h)
        assert s.u_d == pytest.approx(0.2, rel=1e-9)
        assert (p.x - m.x) / (2 * h) == pytest.approx(s.dx, abs=1e-6)
        assert (p.y - m.y) / (2 * h) == pytest.approx(s.dy, abs=1e-6)
        assert wrap(s.theta - math.atan2(s.dy, s.dx)) == pytest.approx(0.0, abs=1e-9)
    ts = np.linspace(0.0, 2.5 * tr.duration_s, 3000)
    samples = [tr.sample(t) for t in ts]
    theta = np.array([s.theta for s in samples])
    r_d = np.array([s.r_d for s in samples])
    # continuous: each step is close to the integral of r_d over it, never off by 2 pi
    turned = 0.5 * (r_d[1:] + r_d[:-1]) * (ts[1] - ts[0])
    assert np.abs(np.diff(theta) - turned).max() < math.pi / 2


# --------------------------------------------------------------------------- contract


@pytest.mark.parametrize("name", SPECS)
def test_sample_is_a_pure_function_of_t(name: str) -> None:
    ts = np.random.default_rng(0).uniform(0.0, T_END, 200)
    forward = [traj(name).sample(t) for t in np.sort(ts)]
    tr = traj(name)
    shuffled = {t: tr.sample(t) for t in ts}
    assert forward == [shuffled[t] for t in np.sort(ts)]
    assert all(isinstance(s, ReferenceSample) for s in forward)


def test_make_trajectory_dispatches_on_kind() -> None:
    expected = {
        "line": LineReference,
        "circle": CircleReference,
        "figure_eight": FigureEightReference,
        "spline": SplineReference,
    }
    for spec in SPECS.values():
        tr = make_trajectory(spec)
        assert type(tr) is expected[spec.kind]
        assert isinstance(tr, Trajectory)


def test_make_trajectory_rejects_unknown_kind() -> None:
    with pytest.raises(UnknownNameError, match="did you mean 'circle'"):
        make_trajectory(types.SimpleNamespace(kind="circel"))  # type: ignore[arg-type]


@pytest.mark.parametrize("name", SPECS)
def test_trajectories_are_frozen(name: str) -> None:
    tr = traj(name)
    with pytest.raises(dataclasses.FrozenInstanceError):
        tr.spec = SPECS[name]  # type: ignore[attr-defined, misc]
    if isinstance(tr, SplineReference):  # its tables are tuples: nothing mutable inside
        slots = [f.name for f in dataclasses.fields(tr) if f.name.startswith("_")]
        assert slots
        assert all(isinstance(getattr(tr, name), tuple) for name in slots)


def test_sample_path() -> None:
    tr = make_trajectory(SPECS["circle"])
    path = sample_path(tr, 30.0, 301)
    assert path.shape == (301, 2)
    assert path.dtype == np.float64
    first, last = tr.sample(0.0), tr.sample(30.0)
    np.testing.assert_allclose(path[0], (first.x, first.y))
    np.testing.assert_allclose(path[-1], (last.x, last.y))
    assert sample_path(tr, 10.0).shape == (500, 2)
    with pytest.raises(ValueError, match="n >= 2"):
        sample_path(tr, 10.0, 1)
