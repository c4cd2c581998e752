"""Identification of the ICR kinematics of a robot from the physics backend.

Martínez et al. 2005 (IJRR 24(10)) and Mandow et al. 2007 (IROS) describe a skid-steer
robot by three instantaneous centres of rotation: those of the left and right tracks,
at y_ICRl > 0 > y_ICRr, and that of the body, at x_ICRv. In the frame of docs/paper.md,
kinematic models (body x forward, y left):

    r = (V_r - V_l) / (y_ICRl - y_ICRr)
    u = (V_r y_ICRl - V_l y_ICRr) / (y_ICRl - y_ICRr)
    v = -x_ICRv r

Identification: drive constant belt speeds V = R W, wait for the steady state, measure
the body-frame velocity (u, v, r) and fit the three coordinates by least squares over
several manoeuvres. The model is linear in them once it is rearranged: the track ICRs
are the points with the belt's velocity, so V_l = u - r y_ICRl and V_r = u - r y_ICRr,
which gives per manoeuvre i

    r_i y_ICRl = u_i - V_l,i,   r_i y_ICRr = u_i - V_r,i,   -r_i x_ICRv = v_i,

three decoupled linear least-squares problems (a straight run, r = 0, carries no
information about them). The effective-gauge factor is chi = (y_ICRl - y_ICRr) / d
(Martínez et al. 2005, IJRR 24(10); Mandow et al. 2007, IROS).

The ICRs of a real track move with speed and turn radius (inertia loads the tracks
sideways in a fast turn), so the fit is made where the robot will run: by default at the
speeds and turn rates of the level's reference (:func:`reference_manoeuvres`), or at a
chosen belt speed (:func:`speed_manoeuvres`); :func:`icr_map` reports how far they move
over a grid of speeds and turn radii (``docs/physics.md``, "What emerges").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sandbox.backends.physics import PhysicsBackend
from sandbox.world.level import Arena, Level, StartPose
from sandbox.world.robot import RobotSpec
from sandbox.world.trajectories import make_trajectory
from sandbox.world.types import Pose, WheelSpeeds

MAP_SPEEDS_MPS = (0.05, 0.1, 0.2)
"""Speeds of the ICR map (:func:`icr_map`) [m/s]."""

MAP_RADII_M = (0.2, 0.5, 1.0, 2.0)
"""Turn radii of the ICR map [m]."""

FALLBACK_RADII_M = (0.5, 1.0)
"""Turn radii used where the reference does not turn (a straight line) [m]."""

TOP_SPEED_FRACTIONS: tuple[tuple[float, float], ...] = (
    (1.0, 0.0),
    (0.0, 1.0),
    (0.8, -0.4),
    (-0.4, 0.8),
    (0.6, -0.6),
    (-0.6, 0.6),
    (1.0, 0.5),
    (0.5, 1.0),
    (1.0, 0.2),
    (0.2, 1.0),
)
"""Manoeuvres near the top speed, as fractions of W_max (left, right): one track
braked, one track reversing, spinning in place, and moderate radii, each mirrored."""

OPEN_FLOOR_M = 200.0
"""Side of the open floor the manoeuvres are driven on [m]."""


@dataclass(frozen=True, slots=True)
class Manoeuvre:
    """One constant wheel-speed manoeuvre and its measured steady state.

    Attributes:
        wheel_left_radps, wheel_right_radps: commanded wheel speeds W [rad/s].
        belt_left_mps, belt_right_mps: measured belt speeds V = R W [m/s].
        u_mps, v_mps: mean steady-state surge and sway of the geometric centre [m/s].
        r_radps: mean steady-state yaw rate [rad/s].
        spread_radps: peak-to-peak yaw rate over the averaging window [rad/s] (steadiness).

    """

    wheel_left_radps: float
    wheel_right_radps: float
    belt_left_mps: float
    belt_right_mps: float
    u_mps: float
    v_mps: float
    r_radps: float
    spread_radps: float

    def to_json(self) -> dict[str, float]:
        """Return a plain dictionary for JSON output."""
        return {
            "wheel_left_radps": self.wheel_left_radps,
            "wheel_right_radps": self.wheel_right_radps,
            "u_mps": self.u_mps,
            "v_mps": self.v_mps,
            "r_radps": self.r_radps,
        }


@dataclass(frozen=True, slots=True)
class IcrFit:
    """Fitted ICR coordinates (Martínez et al. 2005) and the fit's quality.

    Attributes:
        y_icr_left_m: y_ICRl, the left track's ICR [m] (> 0).
        y_icr_right_m: y_ICRr, the right track's ICR [m] (< 0).
        x_icr_v_m: x_ICRv, the body's ICR along x [m]; v = -x_ICRv r.
        chi: effective-gauge factor (y_ICRl - y_ICRr) / d [-].
        track_gauge_m: the real gauge d [m].
        rms_u_mps, rms_v_mps, rms_r_radps: RMS residuals of the fitted model's (u, v, r)
            against the measured ones [m/s, m/s, rad/s].
        manoeuvres: the manoeuvres used.

    """

    y_icr_left_m: float
    y_icr_right_m: float
    x_icr_v_m: float
    chi: float
    track_gauge_m: float
    rms_u_mps: float
    rms_v_mps: float
    rms_r_radps: float
    manoeuvres: tuple[Manoeuvre, ...]

    def predict(self, belt_left: float, belt_right: float) -> tuple[float, float, float]:
        """Predict (u [m/s], v [m/s], r [rad/s]) for belt speeds [m/s], eq. (4) with the fit."""
        span = self.y_icr_left_m - self.y_icr_right_m
        r = (belt_right - belt_left) / span
        u = (belt_right * self.y_icr_left_m - belt_left * self.y_icr_right_m) / span
        return u, -self.x_icr_v_m * r, r

    def to_json(self) -> dict[str, Any]:
        """Return a plain dictionary for JSON output."""
        return {
            "y_icr_left_m": self.y_icr_left_m,
            "y_icr_right_m": self.y_icr_right_m,
            "x_icr_v_m": self.x_icr_v_m,
            "chi": self.chi,
            "track_gauge_m": self.track_gauge_m,
            "rms_u_mps": self.rms_u_mps,
            "rms_v_mps": self.rms_v_mps,
            "rms_r_radps": self.rms_r_radps,
            "manoeuvres": [m.to_json() for m in self.manoeuvres],
        }


def open_floor(level: Level) -> Level:
    """Copy ``level`` onto a large floor without walls or stones, robot in the middle."""
    half = 0.5 * OPEN_FLOOR_M
    return level.model_copy(
        update={
            "arena": Arena(width_m=OPEN_FLOOR_M, height_m=OPEN_FLOOR_M, walls=False),
            "stones": [],
            "start": StartPose(x_m=half, y_m=half, theta_deg=0.0),
        }
    )


def on_patch(level: Level, name: str) -> Level:
    """Copy ``level`` with its robot on the floor of the terrain patch ``name``.

    The robot takes the patch's mu_long, mu_lat and rolling resistance (those the patch
    leaves unset stay the robot's) and the patches go, so that :func:`identify_icr` fits
    the ICRs of that floor.

    Raises:
        ValueError: the level has no patch of that name (the message lists its patches).
    """
    for patch in level.terrain:
        if patch.name == name:
            update = {
                key: value
                for key in ("mu_long", "mu_lat", "rolling_resistance")
                if (value := getattr(patch, key)) is not None
            }
            return level.model_copy(
                update={"robot": level.robot.model_copy(update=update), "terrain": []}
            )
    if not level.terrain:
        raise ValueError(f"no terrain patch named {name!r}: the level has no terrain patches")
    names = ", ".join(repr(p.name) for p in level.terrain if p.name) or "none has a name"
    raise ValueError(f"no terrain patch named {name!r} (the level's patches: {names})")


def measure_steady_state(
    backend: PhysicsBackend,
    wheels: WheelSpeeds,
    settle_s: float | None = None,
    window_s: float = 2.0,
) -> Manoeuvre:
    """Drive ``wheels`` [rad/s] from rest, let it settle, then average (u, v, r).

    The robot starts at the floor's centre each time, so every manoeuvre is independent.
    The belt speeds are those of the measured wheels (the wheel loop has settled).

    Args:
        backend: a physics backend on an open floor (:func:`open_floor`).
        wheels: the wheel speed command [rad/s].
        settle_s: time allowed to reach the steady state [s]; by default the larger of
            3 s and ten wheel-loop time constants.
        window_s: averaging window [s], sampled every 10 ms.

    """
    spec = backend.spec
    if settle_s is None:
        settle_s = max(3.0, 10.0 * spec.wheel_time_constant_s)
    half = 0.5 * OPEN_FLOOR_M
    backend.reset(Pose(half, half, 0.0))
    dt = backend.dt
    backend.advance(wheels, max(1, round(settle_s / dt)))
    sample_steps = max(1, round(0.01 / dt))
    samples = max(1, round(window_s / (sample_steps * dt)))
    rows = np.empty((samples, 5))
    for i in range(samples):
        backend.advance(wheels, sample_steps)
        state = backend.state()
        rows[i] = (
            state.twist.u,
            state.twist.v,
            state.twist.r,
            state.wheels.left,
            state.wheels.right,
        )
    mean = rows.mean(axis=0)
    radius = spec.wheel_radius_m
    return Manoeuvre(
        wheel_left_radps=wheels.left,
        wheel_right_radps=wheels.right,
        belt_left_mps=radius * float(mean[3]),
        belt_right_mps=radius * float(mean[4]),
        u_mps=float(mean[0]),
        v_mps=float(mean[1]),
        r_radps=float(mean[2]),
        spread_radps=float(np.ptp(rows[:, 2])),
    )


def fit_icr(
    manoeuvres: Sequence[Manoeuvre], track_gauge_m: float, *, min_turning: int = 2
) -> IcrFit:
    """Least-squares ICR coordinates from steady-state manoeuvres.

    Solves r_i y_ICRl = u_i - V_l,i, r_i y_ICRr = u_i - V_r,i and -r_i x_ICRv = v_i in
    the least-squares sense (module docstring). One turning manoeuvre determines the
    three coordinates exactly; ``min_turning`` asks for more, so that the residuals say
    how well one set of ICRs describes them all.

    Raises:
        ValueError: fewer than ``min_turning`` manoeuvres turn (|r| > 1e-6 rad/s).

    """
    turning = [m for m in manoeuvres if abs(m.r_radps) > 1e-6]
    if len(turning) < max(1, min_turning):
        raise ValueError(f"the ICR fit needs at least {max(1, min_turning)} manoeuvres that turn")
    r = np.array([m.r_radps for m in manoeuvres])
    u = np.array([m.u_mps for m in manoeuvres])
    v = np.array([m.v_mps for m in manoeuvres])
    vl = np.array([m.belt_left_mps for m in manoeuvres])
    vr = np.array([m.belt_right_mps for m in manoeuvres])
    rr = float(r @ r)
    y_left = float(r @ (u - vl)) / rr
    y_right = float(r @ (u - vr)) / rr
    x_v = -float(r @ v) / rr
    span = y_left - y_right
    r_fit = (vr - vl) / span
    u_fit = (vr * y_left - vl * y_right) / span
    v_fit = -x_v * r_fit
    return IcrFit(
        y_icr_left_m=y_left,
        y_icr_right_m=y_right,
        x_icr_v_m=x_v,
        chi=span / track_gauge_m,
        track_gauge_m=track_gauge_m,
        rms_u_mps=_rms(u_fit - u),
        rms_v_mps=_rms(v_fit - v),
        rms_r_radps=_rms(r_fit - r),
        manoeuvres=tuple(manoeuvres),
    )


def fits_by_turn_direction(fit: IcrFit) -> dict[str, IcrFit]:
    """The fit's manoeuvres refitted per turn direction: ``left`` (r > 0), ``right`` (r < 0).

    One set of ICRs fitted to mirrored turns is symmetric (y_ICRl = -y_ICRr for a
    symmetric robot), but the ICRs of a turn need not be: the pair shifts sideways with
    the direction of the turn, by a few per cent of the gauge on a grippy floor and far
    more on ice (``docs/physics.md``, "What emerges"). This is what an online estimator
    sees in a steady turn. A direction without a turning manoeuvre is left out; a
    direction with one manoeuvre is fitted exactly (its residuals are zero by
    construction, not a check).
    """
    out: dict[str, IcrFit] = {}
    for name, sign in (("left", 1.0), ("right", -1.0)):
        subset = [m for m in fit.manoeuvres if sign * m.r_radps > 1e-6]
        if subset:
            out[name] = fit_icr(subset, fit.track_gauge_m, min_turning=1)
    return out


def _rms(values: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(values**2)))


def turn_wheels(spec: RobotSpec, speed_mps: float, rate_radps: float) -> tuple[float, float]:
    """Wheel speeds [rad/s] for surge ``speed_mps`` and yaw rate ``rate_radps``.

    The ideal differential drive's V = u -+ c r (c the half gauge), scaled down together
    to W_max if a wheel would exceed it; the manoeuvres only need to be in the regime, the
    fit measures what the robot really does.
    """
    c, radius = spec.half_gauge_m, spec.wheel_radius_m
    left = (speed_mps - c * rate_radps) / radius
    right = (speed_mps + c * rate_radps) / radius
    top = max(abs(left), abs(right))
    scale = min(1.0, spec.max_wheel_speed_radps / top) if top > 0.0 else 1.0
    return left * scale, right * scale


def speed_manoeuvres(
    spec: RobotSpec, speed_mps: float, radii_m: Sequence[float] = FALLBACK_RADII_M
) -> list[tuple[float, float]]:
    """Turns at ``speed_mps`` [m/s] on each radius [m], both ways (left and right)."""
    out = []
    for radius in radii_m:
        rate = speed_mps / radius
        out.append(turn_wheels(spec, speed_mps, rate))
        out.append(turn_wheels(spec, speed_mps, -rate))
    return out


def reference_manoeuvres(level: Level, samples: int = 4) -> list[tuple[float, float]]:
    """Manoeuvres at the surge and yaw rate of the level's reference, both ways.

    The reference is sampled at ``samples`` evenly spaced times over the level's
    duration; every distinct (u_d, r_d) becomes a turn and its mirror. A reference that
    never turns (a line) is fitted with turns of ``FALLBACK_RADII_M`` at its speed.
    """
    traj = make_trajectory(level.trajectory)
    duration = level.timing.duration_s
    pairs: list[tuple[float, float]] = []
    speed = 0.0
    for i in range(samples):
        ref = traj.sample(duration * (i + 0.5) / samples)
        speed = max(speed, ref.u_d)
        if abs(ref.r_d) > 1e-6 and ref.u_d > 0.0:
            pair = (round(ref.u_d, 6), round(abs(ref.r_d), 6))
            if pair not in pairs:
                pairs.append(pair)
    spec = level.robot
    if not pairs:
        return speed_manoeuvres(spec, speed if speed > 0.0 else spec.max_track_speed_mps)
    out = []
    for u, r in pairs:
        out.append(turn_wheels(spec, u, r))
        out.append(turn_wheels(spec, u, -r))
    return out


def identify_icr(
    level: Level,
    speeds: Sequence[tuple[float, float]] | None = None,
    *,
    speed_mps: float | None = None,
) -> IcrFit:
    """Identify y_ICRl, y_ICRr and x_ICRv of the level's robot on the physics backend.

    Each manoeuvre holds constant wheel speeds from rest on an open floor (the level's
    robot and timing; no walls, no stones), waits for the steady state (3 s, or ten
    wheel-loop time constants if longer; :func:`measure_steady_state`) and averages the
    body-frame velocity over 2 s; the ICRs are then fitted by least squares
    (Martínez et al. 2005; module docstring).

    Args:
        level: the level whose robot, physics rate and reference are used.
        speeds: (left, right) wheel speeds [rad/s], one pair per manoeuvre; by default
            the reference's (:func:`reference_manoeuvres`).
        speed_mps: instead, fit at this belt speed [m/s] (:func:`speed_manoeuvres`).

    Returns:
        The fitted ICRs, chi and the residuals.

    Raises:
        ValueError: a speed exceeds W_max or is not finite, or fewer than two
            manoeuvres turn.

    """
    spec = level.robot
    wmax = spec.max_wheel_speed_radps
    if speeds is None:
        if speed_mps is not None:
            if not (math.isfinite(speed_mps) and 0.0 < speed_mps <= spec.max_track_speed_mps):
                raise ValueError(
                    f"speed {speed_mps} m/s must be > 0 and at most the top belt speed "
                    f"{spec.max_track_speed_mps:g} m/s"
                )
            speeds = speed_manoeuvres(spec, speed_mps)
        else:
            speeds = reference_manoeuvres(level)
    for left, right in speeds:
        if not (math.isfinite(left) and math.isfinite(right)) or max(
            abs(left), abs(right)
        ) > wmax * (1.0 + 1e-12):
            raise ValueError(
                f"wheel speeds ({left}, {right}) rad/s must be finite and within "
                f"W_max = {wmax} rad/s"
            )
    backend = PhysicsBackend(open_floor(level), np.random.default_rng(0))
    manoeuvres = [
        measure_steady_state(backend, WheelSpeeds(float(left), float(right)))
        for left, right in speeds
    ]
    return fit_icr(manoeuvres, spec.track_gauge_m)


def icr_map(
    level: Level,
    speeds_mps: Sequence[float] = MAP_SPEEDS_MPS,
    radii_m: Sequence[float] = MAP_RADII_M,
) -> list[dict[str, float]]:
    """The ICRs fitted from a left and a right turn at every speed and turn radius.

    Returns:
        One row per (speed [m/s], radius [m]): the speed, the radius, y_ICRl, y_ICRr,
        x_ICRv [m] and chi [-].
    """
    rows = []
    for speed in speeds_mps:
        for radius in radii_m:
            fit = identify_icr(level, speed_manoeuvres(level.robot, speed, [radius]))
            rows.append(
                {
                    "speed_mps": speed,
                    "radius_m": radius,
                    "y_icr_left_m": fit.y_icr_left_m,
                    "y_icr_right_m": fit.y_icr_right_m,
                    "x_icr_v_m": fit.x_icr_v_m,
                    "chi": fit.chi,
                }
            )
    return rows
