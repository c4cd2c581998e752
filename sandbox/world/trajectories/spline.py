"""A C2 cubic spline through waypoints, driven at constant speed along its arc length."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline  # type: ignore[import-untyped, unused-ignore]

from sandbox.world.level import (
    SplineTrajectory,
)
from sandbox.world.trajectories.base import (
    _GAUSS_ORDER,
    _MAX_TABLE_TURN_RAD,
    _MIN_CHORD_M,
    _MIN_PARAMETRIC_SPEED,
    _NEWTON_MAX_ITERATIONS,
    _SPLINE_SUBDIVISIONS,
    _TWO_PI,
    FloatArray,
    held_sample,
    moving_sample,
)
from sandbox.world.types import ReferenceSample, wrap_angle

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
            return held_sample(t, x0, y0, self._node_theta[0])
        s = spec.speed_mps * tau
        laps = 0
        if spec.closed:
            laps = math.floor(s / self.length_m)
            s -= laps * self.length_m
        elif s > self.length_m:
            x1, y1 = spec.waypoints_m[-1]
            return held_sample(t, x1, y1, self._node_theta[-1])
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
        return moving_sample(t, x, y, theta, v * sig_s * d1x, v * sig_s * d1y, ax_t, ay_t)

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
