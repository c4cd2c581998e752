"""The friction step of many robots at once: the physics backend's functions on arrays.

``sandbox.backends.physics.friction`` writes the friction law and the linearly implicit
step once, for plain floats (one robot) and for numpy arrays (one value per robot):
:func:`step_sums` sums every contact's friction and conductances, :func:`implicit_wrench`
solves the step. Here the contacts of R robots are regrouped contact by contact into
arrays over robots (:class:`Constants`), and :func:`batch_step` runs the very same
operations the single-robot backend runs, in the same order, so every robot gets the
same bits. A robot on a bump or a terrain patch takes its own contacts at its pose
(``sandbox.backends.physics.pose_terms``), summed as the backend sums them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sandbox.backends.physics import (
    RELINEARISATIONS,
    SETTLED_MPS,
    ContactTerms,
    FlatTrack,
    Layout,
    StepSums,
    contact_terms,
    flat_sums,
    flat_tracks,
    implicit_wrench,
    relinearisation_gap,
    robot_coefficients,
    step_sums,
)
from sandbox.backends.physics.motors import (
    MotorConstants,
    TrackDrive,
    belt_row,
    belt_speed,
    couple,
    drive_begin,
    drive_end,
    motor_constants,
    track_levers,
    voltage_mode,
)
from sandbox.sim.drive import lag_factor
from sandbox.world.robot import RobotSpec

FloatArray = NDArray[np.float64]

OwnTerms = Callable[[int, tuple[float, float], tuple[float, float]], list[ContactTerms] | None]
"""Robot i's own contacts at a position and rotation, or None for its flat-ground ones."""

_SCALARS = (
    "eps2",
    "radius",
    "lag",
    "wmax",
    "mass",
    "inertia",
    "top_speed",
    "gain",
    "emf",
    "volts",
    "kp",
    "ki",
    "wheel_inertia",
    "lever_l",
    "lever_r",
)


def _scalars(spec: RobotSpec, dt: float) -> dict[str, float]:
    eps = spec.slip_epsilon_mps
    motor = motor_constants(spec, dt)
    lever_l, lever_r = track_levers(spec)
    return {
        "eps2": eps * eps,
        "radius": spec.wheel_radius_m,
        "lag": lag_factor(dt, spec.wheel_time_constant_s),
        "wmax": spec.max_wheel_speed_radps,
        "mass": spec.mass_kg,
        "inertia": spec.moment_of_inertia,
        "top_speed": spec.max_track_speed_mps,
        "gain": motor.gain,
        "emf": motor.emf,
        "volts": motor.volts,
        "kp": motor.kp,
        "ki": motor.ki,
        "wheel_inertia": motor.inertia,
        "lever_l": lever_l,
        "lever_r": lever_r,
    }


def flat_terms(spec: RobotSpec) -> list[ContactTerms]:
    """A robot's flat-ground contacts, exactly as its physics backend builds them."""
    layout = Layout(spec)
    return contact_terms(spec, layout, *robot_coefficients(spec, len(layout.loads)))


@dataclass(slots=True)
class Constants:
    """Per-robot constants as (R,) arrays, and the flat-ground contacts over robots."""

    values: dict[str, FloatArray]
    flat: list[ContactTerms]
    tracks: tuple[FlatTrack, ...] = ()

    def __post_init__(self) -> None:
        self.tracks = flat_tracks(self.flat)

    @property
    def motor(self) -> MotorConstants:
        """The drives' constants over robots (``motors.motor_constants``)."""
        v = self.values
        return MotorConstants(
            v["gain"],
            v["emf"],
            v["volts"],
            v["kp"],
            v["ki"],
            v["wheel_inertia"],
            v["lag"],
            v["radius"],
        )

    @classmethod
    def of(cls, specs: Sequence[RobotSpec], dt: float) -> Constants:
        """The constants of ``specs``, one entry per robot."""
        rows = [_scalars(s, dt) for s in specs]
        values = {key: np.array([r[key] for r in rows], dtype=np.float64) for key in _SCALARS}
        flats = [flat_terms(s) for s in specs]
        flat = []
        for k in range(len(flats[0])):
            fields = [np.array([f[k][j] for f in flats], dtype=np.float64) for j in range(8)]
            flat.append(ContactTerms(fields[0], fields[1], flats[0][k].side, *fields[3:]))
        return cls(values, flat)

    def set_row(self, i: int, spec: RobotSpec, dt: float) -> None:
        """Replace robot ``i``'s constants by those of ``spec`` (same contact count)."""
        for key, value in _scalars(spec, dt).items():
            self.values[key][i] = value
        for k, term in enumerate(flat_terms(spec)):
            for j, value in enumerate(term):
                if j != 2:  # the side is shared by every robot
                    column: FloatArray = self.flat[k][j]  # type: ignore[assignment]
                    column[i] = value
        self.tracks = flat_tracks(self.flat)

    def __getitem__(self, key: str) -> FloatArray:
        return self.values[key]


def cos_sin(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``cos`` and ``sin`` element by element with the C library's, as pymunk computes them.

    numpy's SIMD versions may differ from them in the last bit.
    """
    values = x.tolist()
    return (
        np.fromiter(map(math.cos, values), np.float64, x.size),
        np.fromiter(map(math.sin, values), np.float64, x.size),
    )


class Drives:
    """Both tracks' drive states over robots, and their voltage branches."""

    def __init__(self, n: int) -> None:
        zero = np.zeros(n)
        self.left = TrackDrive(zero, zero, zero)
        self.right = TrackDrive(zero, zero, zero)
        self.modes = (zero, zero)

    def zero(self, i: int) -> None:
        """Robot ``i`` at rest."""
        for drive in (self.left, self.right):
            for column in drive:
                column[i] = 0.0
        for column in self.modes:
            column[i] = 0.0


def batch_step(
    k: Constants,
    snap: FloatArray,
    drives: Drives,
    cmd_l: FloatArray,
    cmd_r: FloatArray,
    dt: float,
    own: Sequence[int] = (),
    own_terms: OwnTerms | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, Callable[[dict[int, FloatArray]], None]]:
    """The physics backend's coupled step of body and belts, for every robot at once.

    Args:
        k: the robots' constants.
        snap: (R, 6) body records: angle [rad], x, y [m], CoM velocity x, y [m/s], yaw
            rate [rad/s].
        drives: the drives (updated by the returned ``finish``).
        cmd_l: (R,) left wheel commands [rad/s] (clipped).
        cmd_r: (R,) right wheel commands [rad/s].
        dt: the physics step [s].
        own: robots whose contacts depend on their pose (bumps, terrain).
        own_terms: their contacts at a pose (``OwnTerms``).

    Returns:
        The force (world frame, x and y) [N], the torque [N m], and ``finish``: called
        after pymunk's step with {robot: its (6,) body record} for the robots that touch
        a wall or rock, it retakes their belts' step and updates ``drives``.
    """
    angle, w = snap[:, 0], snap[:, 5]
    vwx, vwy = snap[:, 3], snap[:, 4]
    n = len(w)
    co, si = cos_sin(angle)
    # Body-frame velocity of the centre of mass.
    vx = co * vwx + si * vwy
    vy = co * vwy - si * vwx
    radius, eps2, zeros = k["radius"], k["eps2"], np.zeros(n)
    motor = k.motor
    levers = (k["lever_l"], k["lever_r"])
    mine: dict[int, list[ContactTerms]] = {}
    if own_terms is not None:
        for i in own:
            terms = own_terms(
                i, (float(snap[i, 1]), float(snap[i, 2])), (float(co[i]), float(si[i]))
            )
            if terms is not None:
                mine[i] = terms

    def sums_at(
        ux: FloatArray, uy: FloatArray, uw: FloatArray, vl: FloatArray, vr: FloatArray
    ) -> StepSums:
        sums = flat_sums(ux, uy, uw, vl, vr, eps2, k.tracks, np.sqrt, zeros)
        if not mine:
            return sums
        columns = [np.array(v, dtype=np.float64) for v in sums]
        for i, terms in mine.items():
            one = step_sums(
                float(ux[i]),
                float(uy[i]),
                float(uw[i]),
                float(vl[i]),
                float(vr[i]),
                float(eps2[i]),
                terms,
                math.sqrt,
                0.0,
            )
            for column, value in zip(columns, one, strict=True):
                column[i] = value
        return StepSums(*columns)

    drive_l, drive_r = drives.left, drives.right
    mode_l, mode_r = drives.modes
    w0l, w0r = drive_l.speed, drive_r.speed
    ref_l, volts_l = drive_begin(drive_l, cmd_l, motor, dt)
    ref_r, volts_r = drive_begin(drive_r, cmd_r, motor, dt)
    mass, inertia = k["mass"], k["inertia"]
    # The step is taken in the frame the body has at its end (turned by r dt).
    ct, st = cos_sin(w * dt)
    qx, qy = ct * vx + st * vy, ct * vy - st * vx
    # As in the physics backend: solved at the start and relinearised at the previous
    # solution's end until it settles; a settled robot keeps its last solution.
    px, py, pw, wl, wr = vx, vy, w, w0l, w0r
    lx, ly = qx, qy
    fx = fy = tq = zeros
    used_l, used_r = mode_l, mode_r
    active = np.ones(n, dtype=bool)
    for _it in range(RELINEARISATIONS + 1):
        sums = sums_at(px, py, pw, radius * wl, radius * wr)
        row_l = belt_row(w0l, wl, volts_l, mode_l, sums.belt_left, sums.cond_left, motor, dt)
        row_r = belt_row(w0r, wr, volts_r, mode_r, sums.belt_right, sums.cond_right, motor, dt)
        coupled = couple(sums, (*row_l, *row_r), (w0l - wl, w0r - wr), levers, radius, dt)
        nfx, nfy, ntq = implicit_wrench(coupled, mass, inertia, dt, qx - px, qy - py, w - pw)
        fx, fy = np.where(active, nfx, fx), np.where(active, nfy, fy)
        tq = np.where(active, ntq, tq)
        ex, ey, ew = qx + dt * nfx / mass, qy + dt * nfy / mass, w + dt * ntq / inertia
        moved = (ex - px, ew - pw)
        nwl = belt_speed(w0l, row_l, sums.cond_left, levers[0], moved, radius, dt)
        nwr = belt_speed(w0r, row_r, sums.cond_right, levers[1], moved, radius, dt)
        nmode_l = voltage_mode(w0l, nwl, volts_l, mode_l, motor, dt)
        nmode_r = voltage_mode(w0r, nwr, volts_r, mode_r, motor, dt)
        gap = relinearisation_gap(ex, ey, ew, lx, ly, pw) + radius * (abs(nwl - wl) + abs(nwr - wr))
        settled = (gap < SETTLED_MPS) & (nmode_l == mode_l) & (nmode_r == mode_r)
        wl, wr = np.where(active, nwl, wl), np.where(active, nwr, wr)
        used_l, used_r = np.where(active, mode_l, used_l), np.where(active, mode_r, used_r)
        mode_l = np.where(active, nmode_l, mode_l)
        mode_r = np.where(active, nmode_r, mode_r)
        active &= ~settled
        if not active.any():
            break
        px, py, pw = ex, ey, ew
        lx, ly = ex, ey
    co, si = co * ct - si * st, si * ct + co * st

    def finish(touching: dict[int, FloatArray]) -> None:
        nonlocal wl, wr, used_l, used_r, mode_l, mode_r
        wl, wr = wl.copy(), wr.copy()
        used_l, used_r, mode_l, mode_r = (
            used_l.copy(),
            used_r.copy(),
            mode_l.copy(),
            mode_r.copy(),
        )
        for i, rec in touching.items():
            # As the physics backend: the belts retake their step at the actual velocity.
            c, s_ = math.cos(float(rec[0])), math.sin(float(rec[0]))
            bvx, bvy, bw = float(rec[3]), float(rec[4]), float(rec[5])
            one = _one(k, i)
            r_i = float(radius[i])
            a_l, a_r = float(w0l[i]), float(w0r[i])
            terms = mine.get(i)
            # Flat ground: the factored sums over the robot's tracks; else the general ones.
            sums_of: Callable[..., StepSums] = flat_sums if terms is None else step_sums
            contacts: Any = one[1] if terms is None else terms
            sums = sums_of(
                c * bvx + s_ * bvy,
                c * bvy - s_ * bvx,
                bw,
                r_i * a_l,
                r_i * a_r,
                float(eps2[i]),
                contacts,
                math.sqrt,
                0.0,
            )
            m1 = one[0]
            ml, mr = float(mode_l[i]), float(mode_r[i])
            vl_i, vr_i = float(volts_l[i]), float(volts_r[i])
            row_l = belt_row(a_l, a_l, vl_i, ml, sums.belt_left, sums.cond_left, m1, dt)
            row_r = belt_row(a_r, a_r, vr_i, mr, sums.belt_right, sums.cond_right, m1, dt)
            nl = belt_speed(a_l, row_l, sums.cond_left, float(levers[0][i]), (0.0, 0.0), r_i, dt)
            nr = belt_speed(a_r, row_r, sums.cond_right, float(levers[1][i]), (0.0, 0.0), r_i, dt)
            wl[i], wr[i] = nl, nr
            used_l[i], used_r[i] = ml, mr
            mode_l[i] = voltage_mode(a_l, nl, vl_i, ml, m1, dt)
            mode_r[i] = voltage_mode(a_r, nr, vr_i, mr, m1, dt)
        drives.left, _ = drive_end(
            drive_l, ref_l, wl, volts_l, used_l, motor, dt, np.minimum, np.maximum
        )
        drives.right, _ = drive_end(
            drive_r, ref_r, wr, volts_r, used_r, motor, dt, np.minimum, np.maximum
        )
        drives.modes = (mode_l, mode_r)

    return co * fx - si * fy, si * fx + co * fy, tq, finish


def _one(k: Constants, i: int) -> tuple[MotorConstants, tuple[FlatTrack, ...]]:
    """Robot ``i``'s drive constants and flat tracks as plain floats."""
    m = k.motor
    motor = MotorConstants(*(float(v[i]) for v in m))
    terms = [
        ContactTerms(
            float(t.a[i]),
            float(t.b[i]),
            t.side,
            float(t.n_mu_long[i]),
            float(t.n_mu_lat[i]),
            float(t.n_roll[i]),
            float(t.push_x[i]),
            float(t.push_y[i]),
        )
        for t in k.flat
    ]
    tracks = flat_tracks(terms)
    return motor, tracks
