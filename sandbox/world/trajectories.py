"""Reference trajectories: a position, its tangent heading and the derivatives controllers need.

Every trajectory is built from a level's trajectory spec (``sandbox.world.level``) with
:func:`make_trajectory` and answers :meth:`Trajectory.sample` at any time, as a pure
function of ``t``: no state changes between calls, so controllers may sample any time in
any order and runs stay deterministic.

The reference is a unicycle whose heading is the path tangent, so from the time
derivatives of (x_d, y_d) (De Luca, Oriolo, Samson 1998; the paper's eq. 10-11, checked
in ERRATA section 2):

    u_d = sqrt(dx^2 + dy^2)                              eq. (10)
    r_d = (ddy dx - ddx dy) / (dx^2 + dy^2)               eq. (11)
    du_d = (dx ddx + dy ddy) / u_d,   v_d = 0

Timing: until ``start_time_s`` (t0) the reference waits at its start point with the
initial tangent heading and every derivative zero; at t0 the velocity jumps from zero to
the path speed (a step the controllers see, kept on purpose: it is what a level that
waits describes). The heading is unwrapped: continuous in t over any number of turns
(ten laps of a counter-clockwise circle add 20 pi). At t0 it equals
``atan2(dy, dx)`` in (-pi, pi].

Kinds:

- ``line``: from ``start_m`` along ``heading_deg`` at ``speed_mps``.
- ``circle``: about ``center_m``, starting at polar angle ``phase_deg``, at constant
  speed; counter-clockwise has r_d = +v/R, clockwise r_d = -v/R.
- ``figure_eight``: the lemniscate of Gerono x = cx + (w/2) sin(phi),
  y = cy + (h/2) sin(2 phi) (extents w x h), with phi = Omega (t - t0) and Omega chosen
  so that the mean speed over a period is ``speed_mps`` (the speed itself varies).
- ``spline``: a C2 cubic spline through the waypoints (chord-length parameter; natural
  ends, or periodic when closed), driven at constant speed along its arc length. An open
  spline holds at its last waypoint once it has been driven; a closed one loops forever.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline  # type: ignore[import-untyped, unused-ignore]

from sandbox.world.errors import UnknownNameError
from sandbox.world.level import (
    CircleTrajectory,
    FigureEightTrajectory,
    LineTrajectory,
    SplineTrajectory,
    TrajectorySpec,
)
from sandbox.world.types import ReferenceSample, wrap_angle

FloatArray = NDArray[np.float64]

_TWO_PI = 2.0 * math.pi
_FIGURE_EIGHT_QUADRATURE_POINTS = 4096  # periodic trapezoid rule: spectrally accurate
_SPLINE_SUBDIVISIONS = 32  # arc-length table nodes per spline segment
_GAUSS_ORDER = 8  # Gauss-Legendre points per arc-length sub-interval
_MIN_CHORD_M = 1e-6  # [m] shorter gaps between consecutive waypoints are rejected
_MIN_PARAMETRIC_SPEED = 1e-2  # [-] |dp/dsigma| below this is a (near) cusp: rejected
_MAX_TABLE_TURN_RAD = math.pi / 4  # [rad] largest heading change between table nodes
_NEWTON_MAX_ITERATIONS = 8


@runtime_checkable
class Trajectory(Protocol):
    """A reference trajectory: anything that can be sampled at a time."""

    def sample(self, t: float) -> ReferenceSample:
        """Return the reference at time ``t`` [s]; a pure function of ``t``."""
        ...


# --------------------------------------------------------------------------- helpers


def _moving(
    t: float, x: float, y: float, theta: float, dx: float, dy: float, ddx: float, ddy: float
) -> ReferenceSample:
    """Build a sample in motion: u_d, r_d (eq. 10-11) and du_d from the derivatives."""
    speed_sq = dx * dx + dy * dy
    u_d = math.sqrt(speed_sq)  # eq. (10)
    r_d = (ddy * dx - ddx * dy) / speed_sq if speed_sq > 0.0 else 0.0  # eq. (11)
    du_d = (dx * ddx + dy * ddy) / u_d if u_d > 0.0 else 0.0
    # positional: the hot path of every control step (fields in ReferenceSample's order)
    return ReferenceSample(t, x, y, theta, dx, dy, ddx, ddy, u_d, 0.0, r_d, du_d)


def _held(t: float, x: float, y: float, theta: float) -> ReferenceSample:
    """Build a sample at rest: every derivative, u_d, r_d and du_d zero."""
    return ReferenceSample(
        t=t,
        x=x,
        y=y,
        theta=theta,
        dx=0.0,
        dy=0.0,
        ddx=0.0,
        ddy=0.0,
        u_d=0.0,
        v_d=0.0,
        r_d=0.0,
        du_d=0.0,
    )


def _require_finite(kind: str, **values: float | Sequence[float]) -> None:
    for name, value in values.items():
        if not np.all(np.isfinite(np.asarray(value, dtype=np.float64))):
            raise ValueError(f"{kind} trajectory: {name} must be finite (got {value!r})")


# --------------------------------------------------------------------------- line


@dataclass(frozen=True, slots=True)
class LineReference:
    """A straight line from ``spec.start_m`` along ``spec.heading_deg``, at constant speed.

    Attributes:
        spec: the level's line spec.

    """

    spec: LineTrajectory
    _cos: float = field(init=False, repr=False)
    _sin: float = field(init=False, repr=False)
    _theta: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        spec = self.spec
        _require_finite("line", start_m=spec.start_m, heading_deg=spec.heading_deg)
        heading = math.radians(spec.heading_deg)
        cos, sin = math.cos(heading), math.sin(heading)
        object.__setattr__(self, "_cos", cos)
        object.__setattr__(self, "_sin", sin)
        object.__setattr__(self, "_theta", math.atan2(sin, cos))

    def sample(self, t: float) -> ReferenceSample:
        """Return the reference at time ``t`` [s]; the heading is constant, in (-pi, pi]."""
        t = float(t)
        x0, y0 = self.spec.start_m
        tau = t - self.spec.start_time_s
        if tau < 0.0:
            return _held(t, x0, y0, self._theta)
        v = self.spec.speed_mps
        dist = v * tau
        return _moving(
            t,
            x0 + dist * self._cos,
            y0 + dist * self._sin,
            self._theta,
            v * self._cos,
            v * self._sin,
            0.0,
            0.0,
        )


# --------------------------------------------------------------------------- circle


@dataclass(frozen=True, slots=True)
class CircleReference:
    """A circle at constant speed: r_d = +v/R counter-clockwise, -v/R clockwise.

    Position: (cx + R cos(alpha), cy + R sin(alpha)) with
    alpha = phase + s Omega (t - t0), s = +1 (counter-clockwise) or -1, Omega = v / R.
    Heading: theta = theta0 + s Omega (t - t0), theta0 = phase + s pi/2 wrapped to
    (-pi, pi], so it is unwrapped analytically.

    Attributes:
        spec: the level's circle spec.
        omega_rad_s: the angular rate v / R [rad/s].
        period_s: the time for one lap, 2 pi R / v [s].

    """

    spec: CircleTrajectory
    omega_rad_s: float = field(init=False)
    period_s: float = field(init=False)
    _sign: float = field(init=False, repr=False)
    _phase: float = field(init=False, repr=False)
    _theta0: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        spec = self.spec
        _require_finite(
            "circle", center_m=spec.center_m, radius_m=spec.radius_m, phase_deg=spec.phase_deg
        )
        sign = 1.0 if spec.counter_clockwise else -1.0
        phase = math.radians(spec.phase_deg)
        tangent = phase + sign * math.pi / 2.0
        omega = spec.speed_mps / spec.radius_m
        object.__setattr__(self, "omega_rad_s", omega)
        object.__setattr__(self, "period_s", _TWO_PI / omega)
        object.__setattr__(self, "_sign", sign)
        object.__setattr__(self, "_phase", phase)
        object.__setattr__(self, "_theta0", math.atan2(math.sin(tangent), math.cos(tangent)))

    def sample(self, t: float) -> ReferenceSample:
        """Return the reference at time ``t`` [s]."""
        t = float(t)
        spec = self.spec
        cx, cy = spec.center_m
        radius = spec.radius_m
        tau = max(t - spec.start_time_s, 0.0)
        turned = self._sign * self.omega_rad_s * tau  # [rad]
        alpha = self._phase + turned
        ca, sa = math.cos(alpha), math.sin(alpha)
        x, y = cx + radius * ca, cy + radius * sa
        theta = self._theta0 + turned
        if t < spec.start_time_s:
            return _held(t, x, y, theta)
        w = self._sign * self.omega_rad_s
        w2 = self.omega_rad_s**2
        return _moving(
            t, x, y, theta, -radius * w * sa, radius * w * ca, -radius * w2 * ca, -radius * w2 * sa
        )


# --------------------------------------------------------------------------- figure-eight


@dataclass(frozen=True, slots=True)
class FigureEightReference:
    """A lemniscate of Gerono of extents w x h, crossing itself at ``center_m``.

    x = cx + (w/2) sin(phi), y = cy + (h/2) sin(2 phi), phi = Omega (t - t0). It starts at
    the crossing heading up and to the right, drives the right lobe clockwise and the left
    lobe counter-clockwise. Omega = 2 pi v / L, where L is the length of one lap (computed
    once, numerically), so the *mean* speed over a lap is ``speed_mps``; the speed varies
    along the lap. Derivatives are analytic.

    Heading: the tangent never points straight up (dx = 0 only where
    dy = -h Omega < 0), so atan2(dy, dx) taken in (-3 pi/2, pi/2] is continuous; the
    figure-eight turns by zero per lap, so this is the unwrapped heading for all t.

    Attributes:
        spec: the level's figure-eight spec.
        lap_length_m: the length of one lap L [m].
        omega_rad_s: the parameter rate Omega [rad/s].
        period_s: the time for one lap, 2 pi / Omega [s].

    """

    spec: FigureEightTrajectory
    lap_length_m: float = field(init=False)
    omega_rad_s: float = field(init=False)
    period_s: float = field(init=False)

    def __post_init__(self) -> None:
        spec = self.spec
        _require_finite(
            "figure_eight", center_m=spec.center_m, width_m=spec.width_m, height_m=spec.height_m
        )
        phi = np.linspace(0.0, _TWO_PI, _FIGURE_EIGHT_QUADRATURE_POINTS, endpoint=False)
        dx_dphi = 0.5 * spec.width_m * np.cos(phi)
        dy_dphi = spec.height_m * np.cos(2.0 * phi)
        length = float(np.mean(np.hypot(dx_dphi, dy_dphi))) * _TWO_PI
        omega = _TWO_PI * spec.speed_mps / length
        object.__setattr__(self, "lap_length_m", length)
        object.__setattr__(self, "omega_rad_s", omega)
        object.__setattr__(self, "period_s", _TWO_PI / omega)

    def sample(self, t: float) -> ReferenceSample:
        """Return the reference at time ``t`` [s]."""
        t = float(t)
        spec = self.spec
        cx, cy = spec.center_m
        half_w, half_h = 0.5 * spec.width_m, 0.5 * spec.height_m
        omega = self.omega_rad_s
        phi = omega * max(t - spec.start_time_s, 0.0)
        s1, c1 = math.sin(phi), math.cos(phi)
        s2, c2 = math.sin(2.0 * phi), math.cos(2.0 * phi)
        dx, dy = half_w * omega * c1, 2.0 * half_h * omega * c2
        theta = math.atan2(dy, dx)
        if theta > math.pi / 2.0:
            theta -= _TWO_PI
        x, y = cx + half_w * s1, cy + half_h * s2
        if t < spec.start_time_s:
            return _held(t, x, y, theta)
        ddx, ddy = -half_w * omega**2 * s1, -4.0 * half_h * omega**2 * s2
        return _moving(t, x, y, theta, dx, dy, ddx, ddy)


# --------------------------------------------------------------------------- spline


@dataclass(frozen=True, slots=True, eq=False)
class SplineReference:
    """A C2 cubic spline through the waypoints, driven at constant speed along its length.

    The spline p(sigma) (``scipy.interpolate.CubicSpline``) is parametrised by cumulative
    chord length sigma [m], with natural ends, or periodic ends through the first waypoint
    again when ``closed``. Constant speed v along the arc length s = v (t - t0): a dense
    table of s(sigma) (Gauss-Legendre per sub-interval) is inverted by Newton's method
    from a cubic Hermite first guess, so sigma(s) is accurate to rounding. With
    sigma_s = 1 / |p'| and sigma_ss = -(p' . p'') / |p'|^4:

        dp/dt = v p'(sigma) sigma_s,   d2p/dt2 = v^2 (p'' sigma_s^2 + p' sigma_ss)

    so u_d = v and du_d = 0 (up to rounding), r_d = v kappa. The heading is
    atan2(p'_y, p'_x) unwrapped against a precomputed table of it (nodes close enough that
    the heading turns by less than pi/4 between them), plus the lap's whole turning
    (a multiple of 2 pi) per completed lap for a closed spline.

    Attributes:
        spec: the level's spline spec.
        length_m: the arc length of the spline (one lap, when closed) [m].
        duration_s: the time to drive it once, ``length_m / speed_mps`` [s]: the lap
            period when closed, the time after t0 from which an open spline holds.
        turning_per_lap_rad: the heading gained per lap of a closed spline (2 pi k;
            0 for an open spline) [rad].

    Raises:
        ValueError: on degenerate waypoints: non-finite values, consecutive waypoints
            closer than 1 um (for a closed spline, also the last and the first), fewer
            than three waypoints for a closed spline, or a spline with a (near) cusp.

    """

    spec: SplineTrajectory
    length_m: float = field(init=False)
    duration_s: float = field(init=False)
    turning_per_lap_rad: float = field(init=False)
    # Per segment: the cubic (ax, bx, cx, dx, ay, by, cy, dy), highest power first, in the
    # local parameter u = sigma - knot [m]; and |dp/du|^2 as a quartic (q4, ..., q0).
    _cubics: tuple[tuple[float, ...], ...] = field(init=False, repr=False)
    _quartics: tuple[tuple[float, ...], ...] = field(init=False, repr=False)
    # Per sub-interval j (equal cuts of a segment's u): its segment and u range [m].
    _sub_seg: tuple[int, ...] = field(init=False, repr=False)
    _sub_lo: tuple[float, ...] = field(init=False, repr=False)
    _sub_hi: tuple[float, ...] = field(init=False, repr=False)
    # Per node (sub-interval ends): arc length s [m], du/ds = 1/|p'| [-], unwrapped heading.
    _node_s: tuple[float, ...] = field(init=False, repr=False)
    _node_rate: tuple[float, ...] = field(init=False, repr=False)
    _node_theta: tuple[float, ...] = field(init=False, repr=False)
    _gauss: tuple[tuple[float, float], ...] = field(init=False, repr=False)  # (x, weight)

    def __post_init__(self) -> None:
        spec = self.spec
        points = np.asarray(spec.waypoints_m, dtype=np.float64)
        if not np.all(np.isfinite(points)):
            raise ValueError("spline trajectory: waypoints must be finite")
        if spec.closed:
            if len(points) < 3:
                raise ValueError(
                    f"spline trajectory: a closed spline needs at least 3 waypoints "
                    f"(got {len(points)})"
                )
            points = np.vstack([points, points[:1]])
        chords = np.hypot(*np.diff(points, axis=0).T)
        for i, chord in enumerate(chords):
            if chord < _MIN_CHORD_M:
                j = (i + 1) % len(spec.waypoints_m)
                hint = (
                    "; a closed spline returns to its first waypoint by itself, so do not "
                    "repeat it at the end"
                    if spec.closed and j == 0
                    else ""
                )
                raise ValueError(
                    f"spline trajectory: waypoints {i} and {j} coincide ({chord:.3g} m apart){hint}"
                )
        knots = np.concatenate([[0.0], np.cumsum(chords)])
        bc_type = "periodic" if spec.closed else "natural"
        spline = CubicSpline(knots, points, axis=0, bc_type=bc_type)
        coef = np.array(spline.c, dtype=np.float64)  # (4, segments, 2), highest power first
        n_seg = coef.shape[1]
        widths = np.diff(knots)
        big_a, big_b, big_c = 3.0 * coef[0], 2.0 * coef[1], coef[2]  # dp/du = A u^2 + B u + C
        quartic = np.stack(
            [
                np.sum(big_a * big_a, axis=1),
                2.0 * np.sum(big_a * big_b, axis=1),
                np.sum(big_b * big_b + 2.0 * big_a * big_c, axis=1),
                2.0 * np.sum(big_b * big_c, axis=1),
                np.sum(big_c * big_c, axis=1),
            ],
            axis=1,
        )  # (segments, 5)

        # Arc-length table: each segment cut into equal sub-intervals of its local parameter.
        k = _SPLINE_SUBDIVISIONS
        sub_seg = np.repeat(np.arange(n_seg), k)
        frac = np.tile(np.arange(k, dtype=np.float64), n_seg)
        sub_lo = widths[sub_seg] * frac / k
        sub_hi = widths[sub_seg] * (frac + 1.0) / k
        sub_hi[frac == k - 1] = widths[sub_seg[frac == k - 1]]  # ends exactly at the knot
        gauss_x, gauss_w = np.polynomial.legendre.leggauss(_GAUSS_ORDER)
        half = 0.5 * (sub_hi - sub_lo)
        u_gauss = (sub_lo + half)[:, None] + half[:, None] * gauss_x[None, :]
        speed_gauss = np.sqrt(_horner(quartic[sub_seg][:, None, :], u_gauss))
        node_s = np.concatenate([[0.0], np.cumsum(half * (speed_gauss @ gauss_w))])

        node_seg = np.append(sub_seg, n_seg - 1)
        node_u = np.append(sub_lo, sub_hi[-1])
        uu = node_u[:, None]
        d1 = (big_a[node_seg] * uu + big_b[node_seg]) * uu + big_c[node_seg]  # (nodes, 2)
        node_speed = np.hypot(d1[:, 0], d1[:, 1])
        min_speed = min(float(node_speed.min()), float(speed_gauss.min()))
        if min_speed < _MIN_PARAMETRIC_SPEED:
            raise ValueError(
                "spline trajectory: the spline through these waypoints (nearly) has a cusp "
                f"(|dp/dsigma| = {min_speed:.3g}); spread the waypoints or avoid hairpins"
            )
        node_theta = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
        if float(np.max(np.abs(np.diff(node_theta)))) > _MAX_TABLE_TURN_RAD:
            raise ValueError(
                "spline trajectory: the spline turns too sharply between waypoints "
                f"(more than pi/4 within 1/{k} of a segment)"
            )
        turning = 0.0
        if spec.closed:
            turning = _TWO_PI * round(float(node_theta[-1] - node_theta[0]) / _TWO_PI)
        length = float(node_s[-1])
        cubics = np.concatenate([coef[:, :, 0].T, coef[:, :, 1].T], axis=1)  # (segments, 8)
        setattr_ = object.__setattr__
        setattr_(self, "length_m", length)
        setattr_(self, "duration_s", length / spec.speed_mps)
        setattr_(self, "turning_per_lap_rad", turning)
        setattr_(self, "_cubics", tuple(tuple(row) for row in cubics.tolist()))
        setattr_(self, "_quartics", tuple(tuple(row) for row in quartic.tolist()))
        setattr_(self, "_sub_seg", tuple(sub_seg.tolist()))
        setattr_(self, "_sub_lo", tuple(sub_lo.tolist()))
        setattr_(self, "_sub_hi", tuple(sub_hi.tolist()))
        setattr_(self, "_node_s", tuple(node_s.tolist()))
        setattr_(self, "_node_rate", tuple((1.0 / node_speed).tolist()))
        setattr_(self, "_node_theta", tuple(node_theta.tolist()))
        setattr_(self, "_gauss", tuple(zip(gauss_x.tolist(), gauss_w.tolist(), strict=True)))

    def sample(self, t: float) -> ReferenceSample:
        """Return the reference at time ``t`` [s]."""
        t = float(t)
        spec = self.spec
        tau = t - spec.start_time_s
        if tau < 0.0:
            x0, y0 = spec.waypoints_m[0]
            return _held(t, x0, y0, self._node_theta[0])
        s = spec.speed_mps * tau
        laps = 0
        if spec.closed:
            laps = math.floor(s / self.length_m)
            s -= laps * self.length_m
        elif s > self.length_m:
            x1, y1 = spec.waypoints_m[-1]
            return _held(t, x1, y1, self._node_theta[-1])
        s = min(max(s, 0.0), self.length_m)
        j = min(max(bisect.bisect_right(self._node_s, s) - 1, 0), len(self._sub_seg) - 1)
        u = self._invert(j, s)
        ax, bx, cx, dx, ay, by, cy, dy = self._cubics[self._sub_seg[j]]
        x = ((ax * u + bx) * u + cx) * u + dx
        y = ((ay * u + by) * u + cy) * u + dy
        d1x, d1y = (3.0 * ax * u + 2.0 * bx) * u + cx, (3.0 * ay * u + 2.0 * by) * u + cy
        d2x, d2y = 6.0 * ax * u + 2.0 * bx, 6.0 * ay * u + 2.0 * by
        norm = math.hypot(d1x, d1y)
        sig_s = 1.0 / norm  # dsigma/ds [-]
        sig_ss = -(d1x * d2x + d1y * d2y) / norm**4  # d2sigma/ds2 [1/m]
        v = spec.speed_mps
        ax_t = v * v * (d2x * sig_s**2 + d1x * sig_ss)
        ay_t = v * v * (d2y * sig_s**2 + d1y * sig_ss)
        # Heading: atan2 unwrapped against the table, interpolated linearly.
        u_lo, u_hi = self._sub_lo[j], self._sub_hi[j]
        th_lo, th_hi = self._node_theta[j], self._node_theta[j + 1]
        ref = th_lo + (u - u_lo) / (u_hi - u_lo) * (th_hi - th_lo)
        theta = ref + wrap_angle(math.atan2(d1y, d1x) - ref) + laps * self.turning_per_lap_rad
        return _moving(t, x, y, theta, v * sig_s * d1x, v * sig_s * d1y, ax_t, ay_t)

    def _invert(self, j: int, s: float) -> float:
        """Find the local parameter u = sigma - knot at arc length ``s`` [m] in sub-interval j.

        A cubic Hermite guess from the table (s and du/ds at both ends), then Newton's
        method on S(u) - s, where S is the node's arc length plus a Gauss-Legendre integral
        over the rest of the way; u is kept inside the sub-interval, which holds the root.
        """
        q4, q3, q2, q1, q0 = self._quartics[self._sub_seg[j]]
        u_lo, u_hi = self._sub_lo[j], self._sub_hi[j]
        s_lo, s_hi = self._node_s[j], self._node_s[j + 1]
        width = s_hi - s_lo
        w = (s - s_lo) / width
        w2, w3 = w * w, w * w * w
        u = (
            (2.0 * w3 - 3.0 * w2 + 1.0) * u_lo
            + (w3 - 2.0 * w2 + w) * width * self._node_rate[j]
            + (-2.0 * w3 + 3.0 * w2) * u_hi
            + (w3 - w2) * width * self._node_rate[j + 1]
        )
        u = min(max(u, u_lo), u_hi)
        tolerance = 1e-15 * max(1.0, u_hi)
        for _ in range(_NEWTON_MAX_ITERATIONS):
            half = 0.5 * (u - u_lo)
            along = 0.0
            for x_g, w_g in self._gauss:
                ug = u_lo + half * (1.0 + x_g)
                along += w_g * math.sqrt((((q4 * ug + q3) * ug + q2) * ug + q1) * ug + q0)
            error = s_lo + half * along - s
            speed = math.sqrt((((q4 * u + q3) * u + q2) * u + q1) * u + q0)
            u_new = min(max(u - error / speed, u_lo), u_hi)
            converged = abs(u_new - u) <= tolerance
            u = u_new
            if converged:
                break
        return u


def _horner(coefficients: FloatArray, u: FloatArray) -> FloatArray:
    """Evaluate polynomials (highest power first, along the last axis) at ``u``."""
    result = np.zeros(np.broadcast_shapes(coefficients.shape[:-1], u.shape))
    for c in np.moveaxis(coefficients, -1, 0):
        result = result * u + c
    return result


# --------------------------------------------------------------------------- factory

_BUILDERS: Mapping[str, Callable[[Any], Trajectory]] = MappingProxyType(
    {
        "line": LineReference,
        "circle": CircleReference,
        "figure_eight": FigureEightReference,
        "spline": SplineReference,
    }
)


def make_trajectory(spec: TrajectorySpec) -> Trajectory:
    """Build the trajectory a level's spec describes, dispatching on ``spec.kind``.

    Raises:
        UnknownNameError: ``spec.kind`` is not a known kind (with a "did you mean").
        ValueError: the spec is degenerate (see :class:`SplineReference`).

    """
    kind = str(getattr(spec, "kind", None))
    try:
        builder = _BUILDERS[kind]
    except KeyError:
        raise UnknownNameError("trajectory kind", kind, list(_BUILDERS)) from None
    return builder(spec)


def sample_path(traj: Trajectory, t_end: float, n: int = 500) -> FloatArray:
    """Sample the reference positions at ``n`` evenly spaced times from 0 to ``t_end`` [s].

    Returns:
        An (n, 2) array of (x, y) [m], for plotting.

    """
    if n < 2:
        raise ValueError(f"sample_path needs n >= 2 (got {n})")
    path = np.empty((n, 2), dtype=np.float64)
    for i, t in enumerate(np.linspace(0.0, float(t_end), n)):
        ref = traj.sample(float(t))
        path[i] = (ref.x, ref.y)
    return path
