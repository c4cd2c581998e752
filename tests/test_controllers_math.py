"""Analytic tests of the tracking controllers: reaching laws, derivatives, signs, guards.

Observations are built by hand from analytic references (circles, a figure-eight, a
crabbing circle with body-frame sway), with no simulator involved.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from controllers import CONTROLLERS, Controller, make_controller
from controllers.kanayama import Kanayama
from controllers.smc1 import Smc1, Smc1Paper, guarded_inverse, sat
from controllers.smc2 import Smc2
from sandbox.world.errors import ParameterError
from sandbox.world.robot import RP6
from sandbox.world.types import (
    Observation,
    Pose,
    ReferenceSample,
    TrackingError,
    TwistCommand,
    WheelMapping,
    WheelSpeeds,
    wrap_angle,
)

# A path returns (x, y, dx, dy, ddx, ddy) at time t, world frame [m, m/s, m/s^2].
Path = Callable[[float], tuple[float, float, float, float, float, float]]


def circle(cx: float, cy: float, radius: float, omega: float, phase: float = 0.0) -> Path:
    """Counter-clockwise for omega > 0; speed radius |omega|, yaw rate omega."""

    def path(t: float) -> tuple[float, float, float, float, float, float]:
        a = phase + omega * t
        c, s = math.cos(a), math.sin(a)
        return (
            cx + radius * c,
            cy + radius * s,
            -radius * omega * s,
            radius * omega * c,
            -radius * omega**2 * c,
            -radius * omega**2 * s,
        )

    return path


def figure_eight(ax: float, ay: float, omega: float) -> Path:
    """x = ax sin(w t), y = ay sin(2 w t): a lemniscate with varying speed (du_d != 0)."""

    def path(t: float) -> tuple[float, float, float, float, float, float]:
        a = omega * t
        return (
            ax * math.sin(a),
            ay * math.sin(2 * a),
            ax * omega * math.cos(a),
            2 * ay * omega * math.cos(2 * a),
            -ax * omega**2 * math.sin(a),
            -4 * ay * omega**2 * math.sin(2 * a),
        )

    return path


def reference(
    path: Path, t: float, crab: float = 0.0, near: float | None = None
) -> ReferenceSample:
    """The reference at t: heading = tangent + crab, body-frame velocities from eq. (10)-(11).

    With a constant crab angle beta the reference body points beta left of its velocity,
    so in its own frame it moves with u_d = V cos beta, v_d = -V sin beta. ``near`` picks
    the branch of the heading closest to a given angle (an unwrapped heading).
    """
    x, y, dx, dy, ddx, ddy = path(t)
    speed = math.hypot(dx, dy)
    theta = math.atan2(dy, dx) + crab
    if near is not None:
        theta = near + wrap_angle(theta - near)
    r_d = (ddy * dx - ddx * dy) / speed**2  # eq. (11)
    du_d = (dx * ddx + dy * ddy) / speed
    return ReferenceSample(
        t=t,
        x=x,
        y=y,
        theta=theta,
        dx=dx,
        dy=dy,
        ddx=ddx,
        ddy=ddy,
        u_d=speed * math.cos(crab),
        v_d=-speed * math.sin(crab),
        r_d=r_d,
        du_d=du_d * math.cos(crab),
    )


def pose_from_error(ref: ReferenceSample, e1: float, e2: float, e3: float) -> Pose:
    """The robot pose whose eq. (6) error relative to ``ref`` is (e1, e2, e3)."""
    theta = ref.theta + e3
    c, s = math.cos(theta), math.sin(theta)
    return Pose(ref.x + e1 * c - e2 * s, ref.y + e1 * s + e2 * c, theta)


def observe(pose: Pose, ref: ReferenceSample) -> Observation:
    return Observation(
        t=ref.t, dt=0.02, pose=pose, reference=ref, wheel_speeds=WheelSpeeds(0.0, 0.0)
    )


def twist(ctrl: Controller, obs: Observation) -> TwistCommand:
    cmd = ctrl.control(obs)
    assert isinstance(cmd, TwistCommand)
    return cmd


def step_eq3(pose: Pose, u: float, v: float, r: float, h: float) -> Pose:
    """One step of eq. (3) (eq. (2) with v = 0), exact for constant (u, v, r)."""
    if abs(r * h) < 1e-12:
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        return Pose(pose.x + h * (u * c - v * s), pose.y + h * (u * s + v * c), pose.theta + r * h)
    th0, th1 = pose.theta, pose.theta + r * h
    # integral of R(theta) (u, v) over theta, divided by r
    ix = (u * (math.sin(th1) - math.sin(th0)) + v * (math.cos(th1) - math.cos(th0))) / r
    iy = (-u * (math.cos(th1) - math.cos(th0)) + v * (math.sin(th1) - math.sin(th0))) / r
    return Pose(pose.x + ix, pose.y + iy, th1)


def reach(s: float, k: float, q: float, phi: float) -> float:
    """Eq. (8) with a boundary layer, written out independently of the controllers."""
    return -k * s - q * max(-1.0, min(1.0, s / phi))


def error_of(pose: Pose, ref: ReferenceSample, wrap: bool = True) -> TrackingError:
    e = TrackingError.between(pose, ref.pose)
    return TrackingError(e.e1, e.e2, wrap_angle(e.e3) if wrap else e.e3)


# --- strategy 1: analytic sliding-variable derivatives --------------------------------


def smc1_sdot(
    err: TrackingError, ref: ReferenceSample, u: float, r: float, k0: float
) -> tuple[float, float]:
    """(ds1, ds2) from the unicycle error dynamics (docs/paper.md) and eq. (7) with k0."""
    e1, e2, e3 = err.e1, err.e2, err.e3
    de1 = u - ref.u_d * math.cos(e3) + r * e2
    de2 = ref.u_d * math.sin(e3) - r * e1
    de3 = r - ref.r_d
    a = k0 * ref.u_d * e2
    return de1, de3 + k0 * (e2 * ref.du_d + ref.u_d * de2) / (1.0 + a * a)


def smc1_s(err: TrackingError, u_d: float, k0: float) -> tuple[float, float]:
    return err.e1, err.e3 + math.atan(k0 * u_d * err.e2)


PATHS: dict[str, Path] = {
    "circle": circle(1.2, 1.3, 0.8, 0.125),  # 0.1 m/s, the paper's RP6 speeds
    "fast-circle": circle(0.0, 0.0, 1.5, 0.6),  # 0.9 m/s
    "figure-eight": figure_eight(1.0, 0.5, 0.4),  # u_d varies, du_d != 0
    "cw-circle": circle(0.5, -0.2, 0.6, -0.3),
}

errors_st = st.tuples(
    st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-math.pi + 0.01, math.pi - 0.01)
)


@settings(max_examples=300, deadline=None)
@given(
    path=st.sampled_from(sorted(PATHS)),
    t=st.floats(0.0, 60.0),
    e=errors_st,
    k0=st.floats(0.5, 50.0),
    k1=st.floats(0.0, 3.0),
    k2=st.floats(0.0, 3.0),
    q1=st.floats(0.0, 0.2),
    q2=st.floats(0.0, 0.5),
    phi=st.floats(0.01, 1.0),
)
def test_smc1_meets_reaching_law(
    path: str,
    t: float,
    e: tuple[float, float, float],
    k0: float,
    k1: float,
    k2: float,
    q1: float,
    q2: float,
    phi: float,
) -> None:
    ctrl = Smc1(Smc1.Params(k0=k0, k1=k1, k2=k2, q1=q1, q2=q2, phi1=phi, phi2=phi))
    ref = reference(PATHS[path], t)
    err = TrackingError(*e)
    big_d = 1.0 + (k0 * ref.u_d * err.e2) ** 2
    assume(abs(big_d - k0 * ref.u_d * err.e1) >= ctrl.params.denominator_floor)
    cmd = twist(ctrl, observe(pose_from_error(ref, *e), ref))
    got = error_of(pose_from_error(ref, *e), ref)
    ds1, ds2 = smc1_sdot(got, ref, cmd.u, cmd.r, k0)
    s1, s2 = smc1_s(got, ref.u_d, k0)
    scale = 1.0 + abs(cmd.r) * (1.0 + abs(got.e1) + abs(got.e2)) + abs(cmd.u) + big_d
    assert ds1 == pytest.approx(reach(s1, k1, q1, phi), abs=1e-12 * scale)
    assert ds2 == pytest.approx(reach(s2, k2, q2, phi), abs=1e-12 * scale)
    assert cmd.v == 0.0
    assert cmd.mapping is WheelMapping.SIGNED


def forward_difference_residual(
    ctrl: Controller,
    path: Path,
    t: float,
    e: tuple[float, float, float],
    h: float,
    surfaces: Callable[[TrackingError, ReferenceSample], tuple[float, ...]],
    law: Callable[[tuple[float, ...]], tuple[float, ...]],
    crab: float = 0.0,
) -> float:
    """max |(s(t+h) - s(t)) / h - reaching law(s(t))|, robot stepped by eq. (3)."""
    ref0 = reference(path, t, crab)
    pose0 = pose_from_error(ref0, *e)
    cmd = twist(ctrl, observe(pose0, ref0))
    pose1 = step_eq3(pose0, cmd.u, cmd.v, cmd.r, h)
    ref1 = reference(path, t + h, crab, near=ref0.theta)
    s0 = surfaces(error_of(pose0, ref0), ref0)
    s1 = surfaces(error_of(pose1, ref1), ref1)
    want = law(s0)
    return max(abs((b - a) / h - w) for a, b, w in zip(s0, s1, want, strict=True))


SMC1_CASES = [
    ("circle", 3.0, (0.3, -0.4, 0.7)),
    ("fast-circle", 1.0, (-0.5, 0.9, -1.2)),
    ("figure-eight", 2.3, (0.2, 0.6, 2.5)),
    ("cw-circle", 7.0, (-0.8, -0.3, -2.9)),
]


@pytest.mark.parametrize(("path", "t", "e"), SMC1_CASES)
def test_smc1_reaching_law_by_finite_differences(
    path: str, t: float, e: tuple[float, float, float]
) -> None:
    ctrl = Smc1()
    p = ctrl.params

    def surfaces(err: TrackingError, ref: ReferenceSample) -> tuple[float, ...]:
        return smc1_s(err, ref.u_d, p.k0)

    def law(s: tuple[float, ...]) -> tuple[float, ...]:
        return reach(s[0], p.k1, p.q1, p.phi1), reach(s[1], p.k2, p.q2, p.phi2)

    coarse = forward_difference_residual(ctrl, PATHS[path], t, e, 1e-5, surfaces, law)
    fine = forward_difference_residual(ctrl, PATHS[path], t, e, 1e-6, surfaces, law)
    assert fine < 1e-4
    # the residual is the O(h) truncation error of the forward difference
    assert fine < 0.2 * coarse or fine < 1e-8


def test_smc1_k0_generalisation_matches_paper_law_at_k0_1() -> None:
    """At k0 = 1 the k0-generalised law is docs/paper.md, first strategy's law, written out."""
    ref = reference(PATHS["figure-eight"], 1.7)
    e1, e2, e3 = 0.25, -0.6, 0.9
    p = Smc1.Params(k0=1.0)
    cmd = twist(Smc1(p), observe(pose_from_error(ref, e1, e2, e3), ref))
    big_d = 1.0 + (ref.u_d * e2) ** 2
    s2 = e3 + math.atan(ref.u_d * e2)
    r = (
        big_d * (ref.r_d - p.k2 * s2 - p.q2 * sat(s2 / p.phi2))
        - e2 * ref.du_d
        - ref.u_d**2 * math.sin(e3)
    ) / (big_d - ref.u_d * e1)
    u = ref.u_d * math.cos(e3) - r * e2 - p.k1 * e1 - p.q1 * sat(e1 / p.phi1)
    assert cmd.r == pytest.approx(r, rel=1e-12)
    assert cmd.u == pytest.approx(u, rel=1e-12)


def test_smc1_on_the_reference_is_feedforward() -> None:
    ref = reference(PATHS["figure-eight"], 4.1)
    cmd = twist(Smc1(), observe(ref.pose, ref))
    assert (cmd.u, cmd.v, cmd.r) == pytest.approx((ref.u_d, 0.0, ref.r_d), abs=1e-15)


def test_smc1_lateral_error_is_corrected_towards_the_path() -> None:
    """Robot left of the path, heading parallel: it turns right (r < r_d)."""
    ref = reference(PATHS["circle"], 0.0)
    left = twist(Smc1(), observe(pose_from_error(ref, 0.0, 0.2, 0.0), ref))
    right = twist(Smc1(), observe(pose_from_error(ref, 0.0, -0.2, 0.0), ref))
    assert left.r < ref.r_d < right.r


def test_heading_wrap_turns_the_short_way() -> None:
    ref = reference(PATHS["circle"], 0.0)
    ctrl = Smc1()
    # e3 = pi - 0.1: turn clockwise (decrease e3); e3 = -(pi - 0.1): counter-clockwise
    ccw_off = twist(ctrl, observe(pose_from_error(ref, 0.0, 0.0, math.pi - 0.1), ref))
    cw_off = twist(ctrl, observe(pose_from_error(ref, 0.0, 0.0, math.pi + 0.1), ref))
    assert ccw_off.r < ref.r_d < cw_off.r
    # a full turn away in the unwrapped heading is no error with the wrap ...
    turn = observe(pose_from_error(ref, 0.0, 0.0, 2 * math.pi), ref)
    assert twist(ctrl, turn).r == pytest.approx(ref.r_d, abs=1e-12)
    # ... but is with the paper's unwrapped e3
    unwrapped = Smc1(Smc1.Params(wrap_heading=False))
    assert twist(unwrapped, turn).r < ref.r_d - 1.0


# --- strategy 1 as printed ---------------------------------------------------------


def printed_residual(err: TrackingError, ref: ReferenceSample, r: float, k0: float) -> float:
    """docs/paper.md, first strategy's prediction of ds2 - (reaching law) for printed eq. (12).

    ds2 = w2 + k0 u_d^2 sin e3 (1/D - 1/(1 - a^2)) - k0 u_d e1 r / D, a = k0 u_d e2.
    """
    a = k0 * ref.u_d * err.e2
    big_d = 1.0 + a * a
    return (
        k0 * ref.u_d**2 * math.sin(err.e3) * (1.0 / big_d - 1.0 / (1.0 - a * a))
        - k0 * ref.u_d * err.e1 * r / big_d
    )


def test_smc1_paper_leaves_the_predicted_residual() -> None:
    ref = reference(PATHS["fast-circle"], 0.5)  # u_d = 0.9 m/s, the regime where |u_d e2| crosses 1
    e = (-0.4, 0.6, 0.8)  # |u_d e2| = 0.54, e1 != 0: both errors of eq. (12) add up
    paper = Smc1Paper()
    p = paper.params
    cmd = twist(paper, observe(pose_from_error(ref, *e), ref))
    err = error_of(pose_from_error(ref, *e), ref, wrap=False)
    ds1, ds2 = smc1_sdot(err, ref, cmd.u, cmd.r, 1.0)
    s1, s2 = smc1_s(err, ref.u_d, 1.0)
    w2 = reach(s2, p.k2, p.q2, p.phi2)
    residual = ds2 - w2
    # eq. (12)'s u-law is right: s1 follows the reaching law
    assert ds1 == pytest.approx(reach(s1, p.k1, p.q1, p.phi1), abs=1e-12)
    # the yaw law is not: an order-one residual, exactly as docs/paper.md derives
    assert abs(residual) > 0.3 * abs(w2)
    assert abs(residual) > 0.1
    assert residual == pytest.approx(printed_residual(err, ref, cmd.r, 1.0), abs=1e-12)
    # the exact law on the same state and surface has none
    exact = Smc1(Smc1.Params(k0=1.0, k1=p.k1, k2=p.k2, q1=p.q1, q2=p.q2, phi1=1.0, phi2=1.0))
    cmd_x = twist(exact, observe(pose_from_error(ref, *e), ref))
    assert smc1_sdot(err, ref, cmd_x.u, cmd_x.r, 1.0)[1] == pytest.approx(w2, abs=1e-12)
    # and a finite-difference step of the unicycle sees the same residual
    fd = forward_difference_residual(
        paper,
        PATHS["fast-circle"],
        0.5,
        e,
        1e-6,
        lambda err, ref: smc1_s(err, ref.u_d, 1.0),
        lambda s: (reach(s[0], p.k1, p.q1, p.phi1), reach(s[1], p.k2, p.q2, p.phi2)),
    )
    assert fd == pytest.approx(abs(residual), abs=1e-4)


@settings(max_examples=200, deadline=None)
@given(
    path=st.sampled_from(sorted(PATHS)),
    t=st.floats(0.0, 60.0),
    e=errors_st,
    k0=st.floats(0.5, 5.0),
)
def test_smc1_paper_residual_matches_errata_everywhere(
    path: str, t: float, e: tuple[float, float, float], k0: float
) -> None:
    ref = reference(PATHS[path], t)
    a = k0 * ref.u_d * e[1]
    assume(abs(1.0 - a * a) > 0.05)
    paper = Smc1Paper(Smc1Paper.Params(k0=k0))
    cmd = twist(paper, observe(pose_from_error(ref, *e), ref))
    err = error_of(pose_from_error(ref, *e), ref, wrap=False)
    ds2 = smc1_sdot(err, ref, cmd.u, cmd.r, k0)[1]
    s2 = smc1_s(err, ref.u_d, k0)[1]
    p = paper.params
    scale = 1.0 + abs(cmd.r) * (1.0 + abs(err.e1)) + 1.0 / abs(1.0 - a * a)
    got = ds2 - reach(s2, p.k2, p.q2, p.phi2)
    assert got == pytest.approx(printed_residual(err, ref, cmd.r, k0), abs=1e-12 * scale)


def test_smc1_paper_residual_vanishes_on_the_path_and_defaults_are_the_print() -> None:
    ref = reference(PATHS["fast-circle"], 0.5)
    paper = Smc1Paper()
    assert paper.params.k0 == 1.0
    assert (paper.params.phi1, paper.params.phi2) == (1.0, 1.0)
    cmd = twist(paper, observe(pose_from_error(ref, 0.0, 0.0, 0.4), ref))
    assert cmd.mapping is WheelMapping.PAPER
    err = error_of(pose_from_error(ref, 0.0, 0.0, 0.4), ref)
    assert printed_residual(err, ref, cmd.r, 1.0) == pytest.approx(0.0, abs=1e-15)
    # with e1 = 0 but u_d e2 != 0 the wrong denominator alone leaves a residual
    err2 = TrackingError(0.0, 0.5, 0.4)
    assert abs(printed_residual(err2, ref, cmd.r, 1.0)) > 0.1


# --- strategy 2 -------------------------------------------------------------------


def smc2_sdot(
    err: TrackingError, ref: ReferenceSample, u: float, v: float, r: float
) -> tuple[float, float, float]:
    """Error derivatives for eq. (3), re-derived here independently of eq. (15)."""
    e1, e2, e3 = err.e1, err.e2, err.e3
    # reference velocity in the world frame, rotated into the robot frame by -e3
    ref_u = ref.u_d * math.cos(e3) + ref.v_d * math.sin(e3)
    ref_v = -ref.u_d * math.sin(e3) + ref.v_d * math.cos(e3)
    return u - ref_u + r * e2, v - ref_v - r * e1, r - ref.r_d


CRAB = 0.3  # [rad] the reference body points 0.3 rad left of its velocity: v_d < 0


@settings(max_examples=300, deadline=None)
@given(
    path=st.sampled_from(sorted(PATHS)),
    t=st.floats(0.0, 60.0),
    crab=st.sampled_from([0.0, CRAB, -0.7]),
    e=errors_st,
    gains=st.tuples(*(st.floats(0.0, 3.0) for _ in range(3))),
    qs=st.tuples(*(st.floats(0.0, 0.5) for _ in range(3))),
    phis=st.tuples(*(st.floats(0.01, 1.0) for _ in range(3))),
)
def test_smc2_meets_reaching_law(
    path: str,
    t: float,
    crab: float,
    e: tuple[float, float, float],
    gains: tuple[float, float, float],
    qs: tuple[float, float, float],
    phis: tuple[float, float, float],
) -> None:
    (k1, k2, k3), (q1, q2, q3), (f1, f2, f3) = gains, qs, phis
    params = Smc2.Params(k1=k1, k2=k2, k3=k3, q1=q1, q2=q2, q3=q3, phi1=f1, phi2=f2, phi3=f3)
    ref = reference(PATHS[path], t, crab)
    pose = pose_from_error(ref, *e)
    cmd = twist(Smc2(params), observe(pose, ref))
    err = error_of(pose, ref)
    sdot = smc2_sdot(err, ref, cmd.u, cmd.v, cmd.r)
    want = (reach(err.e1, k1, q1, f1), reach(err.e2, k2, q2, f2), reach(err.e3, k3, q3, f3))
    assert sdot == pytest.approx(want, abs=1e-12 * (1.0 + abs(cmd.r) * 3.0))
    assert cmd.mapping is WheelMapping.PAPER


@pytest.mark.parametrize(("path", "t", "e"), SMC1_CASES)
@pytest.mark.parametrize("crab", [0.0, CRAB])
def test_smc2_reaching_law_by_finite_differences(
    path: str, t: float, e: tuple[float, float, float], crab: float
) -> None:
    ctrl = Smc2()
    p = ctrl.params

    def surfaces(err: TrackingError, ref: ReferenceSample) -> tuple[float, ...]:
        return err.e1, err.e2, err.e3  # eq. (13)

    def law(s: tuple[float, ...]) -> tuple[float, ...]:
        return (
            reach(s[0], p.k1, p.q1, p.phi1),
            reach(s[1], p.k2, p.q2, p.phi2),
            reach(s[2], p.k3, p.q3, p.phi3),
        )

    coarse = forward_difference_residual(ctrl, PATHS[path], t, e, 1e-5, surfaces, law, crab)
    fine = forward_difference_residual(ctrl, PATHS[path], t, e, 1e-6, surfaces, law, crab)
    assert fine < 1e-4
    assert fine < 0.2 * coarse or fine < 1e-8


def test_smc2_is_eq16_as_printed() -> None:
    ref = reference(PATHS["figure-eight"], 2.0, CRAB)
    e1, e2, e3 = 0.3, -0.2, 0.5
    p = Smc2.Params(q1=0.0, q2=0.0, q3=0.0)
    cmd = twist(Smc2(p), observe(pose_from_error(ref, e1, e2, e3), ref))
    r = ref.r_d - p.k3 * e3
    v = r * e1 - ref.u_d * math.sin(e3) + ref.v_d * math.cos(e3) - p.k2 * e2
    u = -r * e2 + ref.v_d * math.sin(e3) + ref.u_d * math.cos(e3) - p.k1 * e1
    assert (cmd.u, cmd.v, cmd.r) == pytest.approx((u, v, r), rel=1e-12)
    assert ref.v_d < 0.0


def test_smc2_on_the_reference_is_feedforward() -> None:
    ref = reference(PATHS["circle"], 1.0, CRAB)
    cmd = twist(Smc2(), observe(ref.pose, ref))
    assert (cmd.u, cmd.v, cmd.r) == pytest.approx((ref.u_d, ref.v_d, ref.r_d), abs=1e-15)


# --- Kanayama -----------------------------------------------------------------------


def kanayama_errors(pose: Pose, ref: ReferenceSample) -> tuple[float, float, float]:
    e = TrackingError.between(pose, ref.pose)
    return -e.e1, -e.e2, -e.e3


def test_kanayama_zero_error_gives_reference_velocities() -> None:
    for name in PATHS:
        ref = reference(PATHS[name], 3.3)
        cmd = twist(Kanayama(), observe(ref.pose, ref))
        assert (cmd.u, cmd.v, cmd.r) == pytest.approx((ref.u_d, 0.0, ref.r_d), abs=1e-15)
        assert cmd.mapping is WheelMapping.SIGNED


def test_kanayama_signs() -> None:
    ref = reference(PATHS["circle"], 0.0)
    ctrl = Kanayama()
    left = twist(ctrl, observe(pose_from_error(ref, 0.0, 0.1, 0.0), ref))
    assert left.r < ref.r_d  # left of the path: turn right
    right = twist(ctrl, observe(pose_from_error(ref, 0.0, -0.1, 0.0), ref))
    assert right.r > ref.r_d
    behind = twist(ctrl, observe(pose_from_error(ref, -0.1, 0.0, 0.0), ref))
    assert behind.u > ref.u_d  # behind: speed up
    ahead = twist(ctrl, observe(pose_from_error(ref, 0.1, 0.0, 0.0), ref))
    assert ahead.u < ref.u_d
    rotated_left = twist(ctrl, observe(pose_from_error(ref, 0.0, 0.0, 0.3), ref))
    assert rotated_left.r < ref.r_d  # heading left of the reference: turn right
    p = ctrl.params
    assert p.ktheta == pytest.approx(2.0 * math.sqrt(p.ky))  # critical damping


@settings(max_examples=200, deadline=None)
@given(path=st.sampled_from(sorted(PATHS)), t=st.floats(0.0, 60.0), e=errors_st)
def test_kanayama_lyapunov_derivative(path: str, t: float, e: tuple[float, float, float]) -> None:
    """dV/dt = -Kx x_e^2 - v_r Ktheta sin^2(theta_e) / Ky along the unicycle dynamics."""
    ref = reference(PATHS[path], t)
    pose = pose_from_error(ref, *e)
    ctrl = Kanayama()
    p = ctrl.params
    cmd = twist(ctrl, observe(pose, ref))
    xe, ye, the = kanayama_errors(pose, ref)
    dxe = cmd.r * ye - cmd.u + ref.u_d * math.cos(the)
    dye = -cmd.r * xe + ref.u_d * math.sin(the)
    dthe = ref.r_d - cmd.r
    vdot = xe * dxe + ye * dye + math.sin(the) * dthe / p.ky
    want = -p.kx * xe**2 - ref.u_d * p.ktheta * math.sin(the) ** 2 / p.ky
    assert vdot == pytest.approx(want, abs=1e-12 * (1.0 + abs(cmd.r) + abs(cmd.u)))
    assert vdot <= 1e-12


# --- guards, finiteness, parameters --------------------------------------------------


def test_guarded_inverse() -> None:
    floor = 0.2
    assert guarded_inverse(0.0, floor) == 0.0
    for den in (0.2, 0.5, -0.3, 7.0, -1e6):
        assert guarded_inverse(den, floor) == 1.0 / den
    dens = np.linspace(-1.0, 1.0, 2001)
    vals = np.array([guarded_inverse(float(d), floor) for d in dens])
    assert np.all(np.abs(vals) <= 1.0 / floor + 1e-12)
    assert np.max(np.abs(np.diff(vals))) < 0.1  # continuous across the band edges


def test_smc1_singular_denominator_is_guarded() -> None:
    ref = reference(PATHS["fast-circle"], 0.0)
    ctrl = Smc1()
    k0, u_d = ctrl.params.k0, ref.u_d
    for e2 in (0.0, 0.05, -0.1):
        big_d = 1.0 + (k0 * u_d * e2) ** 2
        e1 = big_d / (k0 * u_d)  # D - k0 u_d e1 = 0
        for de1 in (0.0, 1e-15, -1e-15, 1e-3):
            cmd = twist(ctrl, observe(pose_from_error(ref, e1 + de1, e2, 0.3), ref))
            assert math.isfinite(cmd.u) and math.isfinite(cmd.r)
        at = twist(ctrl, observe(pose_from_error(ref, e1, e2, 0.3), ref))
        assert abs(at.r) < 1e-6  # no yaw authority over s2 there: r -> 0


def test_smc1_paper_singularity_gives_finite_commands() -> None:
    ref = reference(PATHS["fast-circle"], 0.0)
    e2 = 1.0 / ref.u_d  # |u_d e2| = 1, the printed singularity
    for de2 in (0.0, 1e-14, -1e-14):
        cmd = twist(Smc1Paper(), observe(pose_from_error(ref, 0.2, e2 + de2, 0.5), ref))
        assert math.isfinite(cmd.u) and math.isfinite(cmd.r)


finite = st.floats(-1e3, 1e3)
K0 = Smc1.Params().k0  # the default controllers' singular sets are hit exactly


@st.composite
def observations(draw: st.DrawFn) -> Observation:
    speed = draw(st.floats(0.0, 10.0))
    ref = ReferenceSample(
        t=draw(st.floats(0.0, 1e4)),
        x=draw(finite),
        y=draw(finite),
        theta=draw(st.floats(-100.0, 100.0)),
        dx=draw(st.floats(-10.0, 10.0)),
        dy=draw(st.floats(-10.0, 10.0)),
        ddx=draw(st.floats(-10.0, 10.0)),
        ddy=draw(st.floats(-10.0, 10.0)),
        u_d=speed,
        v_d=draw(st.floats(-2.0, 2.0)),
        r_d=draw(st.floats(-20.0, 20.0)),
        du_d=draw(st.floats(-10.0, 10.0)),
    )
    if draw(st.booleans()):
        pose = Pose(draw(finite), draw(finite), draw(st.floats(-100.0, 100.0)))
    else:  # near or on the singular sets of smc1 (D = k0 u_d e1) and of the print
        e2 = (
            draw(st.sampled_from([0.0, 1.0, -1.0]))
            / max(speed, 1e-3)
            * draw(st.sampled_from([1.0, 1 / K0]))
        )
        big_d = 1.0 + (K0 * speed * e2) ** 2
        e1 = draw(st.sampled_from([0.0, big_d / max(K0 * speed, 1e-3)]))
        pose = pose_from_error(ref, e1, e2, draw(st.floats(-4.0, 4.0)))
    return observe(pose, ref)


MINE = ["smc1", "smc1-paper", "smc2", "kanayama"]


@settings(max_examples=400, deadline=None)
@given(name=st.sampled_from(MINE), obs=observations())
def test_commands_are_finite(name: str, obs: Observation) -> None:
    cmd = twist(make_controller(name), obs)
    assert math.isfinite(cmd.u) and math.isfinite(cmd.v) and math.isfinite(cmd.r)


@pytest.mark.parametrize("name", MINE)
def test_registered_and_built_with_defaults(name: str) -> None:
    assert name in CONTROLLERS
    ctrl = make_controller(name)
    assert isinstance(ctrl, Controller)
    ctrl.reset(RP6, np.random.default_rng(0))
    ref = reference(PATHS["circle"], 0.0)
    obs = observe(pose_from_error(ref, 0.1, -0.1, 0.2), ref)
    assert twist(ctrl, obs) == twist(ctrl, obs)  # static: same input, same command


@pytest.mark.parametrize(
    ("name", "params"),
    [
        ("smc1", {"k9": 1}),
        ("smc1", {"k1": -1.0}),
        ("smc1", {"phi1": 0.0}),
        ("smc1", {"k0": 0.0}),
        ("smc1", {"denominator_floor": 2.0}),
        ("smc1", {"mapping": "sideways"}),
        ("smc1-paper", {"k3": 1.0}),
        ("smc1-paper", {"phi2": -0.1}),
        ("smc2", {"k4": 1.0}),
        ("smc2", {"q3": -1.0}),
        ("smc2", {"phi3": 0.0}),
        ("kanayama", {"kz": 1.0}),
        ("kanayama", {"ky": 0.0}),
        ("kanayama", {"kx": "fast"}),
    ],
)
def test_bad_parameters_raise(name: str, params: dict[str, Any]) -> None:
    with pytest.raises(ParameterError):
        make_controller(name, params)


def test_parameters_are_applied() -> None:
    ctrl = make_controller("smc1", {"k0": 5.0, "mapping": "paper"})
    assert isinstance(ctrl, Smc1)
    assert ctrl.params.k0 == 5.0
    ref = reference(PATHS["circle"], 0.0)
    assert twist(ctrl, observe(ref.pose, ref)).mapping is WheelMapping.PAPER
    smc2 = make_controller("smc2", {"mapping": "signed"})
    assert twist(smc2, observe(ref.pose, ref)).mapping is WheelMapping.SIGNED
