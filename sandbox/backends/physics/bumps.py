"""Bumps under the tracks: the track line rides on the stone's height profile.

A bump is a low mound h(rho) = h cos^2(pi rho / 2R) (rho from its centre, R its radius).
A track's ground contact is the segment y = +-c, |x| <= L/2 of the body frame, not only its
sample points (``docs/physics.md``, "Bumps"). When that segment passes within R of a bump's
centre, the track rests on the bump at the segment's point nearest the centre, the
*pivot*, at distance rho_p and lift z = h(rho_p):

- load: the pivot carries the fraction q = z / h of the track's load (all of it on the
  top), the track's sample contacts keep 1 - q of theirs; the pivot grips with the
  bump's ``friction_scale``;
- jolt: lifting the track by z raises the body's weight as if the track's share W_side of
  it went up by z (the body tilts about the other track), a potential U = W_side z. Its
  force, -grad U = W_side |h'(rho_p)| away from the bump's centre, acts at the pivot. It
  is a gradient, so crossing a bump with no friction gives back the energy it took.

All of it depends on where the segment is, not on how many samples it has, so the jolt
converges as the samples are refined.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from sandbox.world.level import Bump
from sandbox.world.robot import RobotSpec


class Pivot(NamedTuple):
    """Where a track rests on a bump (body frame, about the geometric centre).

    Attributes:
        side: 0 left track, 1 right track.
        x: pivot x [m].
        y: pivot y [m] (+-c).
        fraction: q = z / h, the share of the track's load on the pivot [-].
        grip: the bump's friction scale [-].
        push_x: the jolt along body x [N] (the track's load times the slope, away
            from the bump's centre).
        push_y: the jolt along body y [N].
    """

    side: int
    x: float
    y: float
    fraction: float
    grip: float
    push_x: float
    push_y: float


def bump_height(rho: float, radius: float, height: float) -> float:
    """Bump profile h(rho) = h cos^2(pi rho / 2R) for rho < R, else 0 [m].

    >>> bump_height(0.0, 0.02, 0.005), bump_height(0.02, 0.02, 0.005) < 1e-20
    (0.005, True)
    """
    if rho >= radius:
        return 0.0
    c = math.cos(0.5 * math.pi * rho / radius)
    return height * c * c


def bump_slope(rho: float, radius: float, height: float) -> float:
    """Magnitude of the bump's slope |dh/drho| = (pi h / 2R) sin(pi rho / R) [-].

    Zero at the centre and at the rim; largest, pi h / 2R, half way out.

    >>> round(bump_slope(0.01, 0.02, 0.005), 6)
    0.392699
    """
    if rho >= radius:
        return 0.0
    return 0.5 * math.pi * height / radius * math.sin(math.pi * rho / radius)


def bumps_under_tracks(
    spec: RobotSpec,
    bumps: Sequence[Bump],
    position: tuple[float, float],
    rotation: tuple[float, float],
) -> list[Bump]:
    """The bumps, of those the robot's box overlaps, that reach a track's contact line.

    Args:
        spec: the robot.
        bumps: bumps the robot's box overlaps.
        position: the robot's geometric centre (x, y) [m].
        rotation: (cos theta, sin theta) of its heading [-].
    """
    px, py = position
    co, si = rotation
    half, c = 0.5 * spec.track_contact_length_m, spec.half_gauge_m
    near = []
    for bump in bumps:
        dx, dy = bump.x_m - px, bump.y_m - py
        bx, by = co * dx + si * dy, co * dy - si * dx
        radius = bump.radius_m
        if abs(bx) < half + radius and (abs(by - c) < radius or abs(by + c) < radius):
            near.append(bump)
    return near


def track_pivots(
    spec: RobotSpec,
    bumps: Sequence[Bump],
    position: tuple[float, float],
    rotation: tuple[float, float],
    side_loads: tuple[float, float],
) -> list[Pivot]:
    """Where each track rests on a bump, if it does (module docstring).

    A track over several bumps rests on the highest; the jolts of all of them add up
    (each is the gradient of its own lift).

    Args:
        spec: the robot.
        bumps: the bumps near the tracks (:func:`bumps_under_tracks`).
        position: the geometric centre (x, y) [m] (world frame).
        rotation: (cos theta, sin theta) of the heading [-].
        side_loads: the nominal loads of the left and right tracks [N].

    Returns:
        At most one pivot per track.
    """
    px, py = position
    co, si = rotation
    half, c = 0.5 * spec.track_contact_length_m, spec.half_gauge_m
    pivots = []
    for side, yline in ((0, c), (1, -c)):
        best: tuple[float, float, float] | None = None  # fraction, x, grip
        push_x = push_y = 0.0
        for bump in bumps:
            dx, dy = bump.x_m - px, bump.y_m - py
            bx, by = co * dx + si * dy, co * dy - si * dx
            xp = min(half, max(-half, bx))
            ex, ey = xp - bx, yline - by
            rho = math.hypot(ex, ey)
            if rho >= bump.radius_m:
                continue
            fraction = bump_height(rho, bump.radius_m, bump.height_m) / bump.height_m
            if best is None or fraction > best[0]:
                best = (fraction, xp, bump.friction_scale)
            if rho > 0.0:
                push = side_loads[side] * bump_slope(rho, bump.radius_m, bump.height_m) / rho
                push_x += push * ex
                push_y += push * ey
        if best is not None:
            pivots.append(Pivot(side, best[1], yline, best[0], best[2], push_x, push_y))
    return pivots
