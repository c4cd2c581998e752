"""The friction step of many robots at once: the physics backend's functions on arrays.

``sandbox.backends.physics.friction`` writes the friction law and the linearly implicit
step once, for plain floats (one robot) and for numpy arrays (one value per robot):
:func:`step_sums` sums every contact's friction and conductances, :func:`implicit_wrench`
solves the step. Here the contacts of R robots are regrouped contact by contact into
arrays over robots (:class:`Constants`), and :func:`batch_wrench` runs the very same
operations the single-robot backend runs, in the same order, so every robot gets the
same bits. A robot on a bump or a terrain patch takes its own contacts at its pose
(``sandbox.backends.physics.pose_terms``), summed as the backend sums them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sandbox.backends.physics import (
    RELINEARISATIONS,
    ContactTerms,
    Layout,
    StepSums,
    contact_terms,
    implicit_wrench,
    robot_coefficients,
    step_sums,
)
from sandbox.sim.drive import lag_factor
from sandbox.world.robot import RobotSpec

FloatArray = NDArray[np.float64]

OwnTerms = Callable[[int, tuple[float, float], tuple[float, float]], list[ContactTerms] | None]
"""Robot i's own contacts at a position and rotation, or None for its flat-ground ones."""

_SCALARS = ("eps2", "radius", "lag", "wmax", "mass", "inertia", "top_speed")


def _scalars(spec: RobotSpec, dt: float) -> dict[str, float]:
    eps = spec.slip_epsilon_mps
    return {"eps2": eps * eps, "radius": spec.wheel_radius_m,
            "lag": lag_factor(dt, spec.wheel_time_constant_s),
            "wmax": spec.max_wheel_speed_radps, "mass": spec.mass_kg,
            "inertia": spec.moment_of_inertia, "top_speed": spec.max_track_speed_mps}


def flat_terms(spec: RobotSpec) -> list[ContactTerms]:
    """A robot's flat-ground contacts, exactly as its physics backend builds them."""
    layout = Layout(spec)
    return contact_terms(spec, layout, *robot_coefficients(spec, len(layout.loads)))


@dataclass(slots=True)
class Constants:
    """Per-robot constants as (R,) arrays, and the flat-ground contacts over robots."""

    values: dict[str, FloatArray]
    flat: list[ContactTerms]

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

    def __getitem__(self, key: str) -> FloatArray:
        return self.values[key]


def cos_sin(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``cos`` and ``sin`` element by element with the C library's, as pymunk computes them.

    numpy's SIMD versions may differ from them in the last bit.
    """
    values = x.tolist()
    return (np.fromiter(map(math.cos, values), np.float64, x.size),
            np.fromiter(map(math.sin, values), np.float64, x.size))


def batch_wrench(
    k: Constants,
    snap: FloatArray,
    wl: FloatArray,
    wr: FloatArray,
    dt: float,
    own: Sequence[int] = (),
    own_terms: OwnTerms | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The force (world frame) [N] and torque [N m] the implicit step applies to each robot.

    Args:
        k: the robots' constants.
        snap: (R, 6) body records: angle [rad], x, y [m], CoM velocity x, y [m/s], yaw
            rate [rad/s].
        wl: (R,) left wheel speeds after the wheel loop [rad/s].
        wr: (R,) right wheel speeds [rad/s].
        dt: the physics step [s].
        own: robots whose contacts depend on their pose (bumps, terrain).
        own_terms: their contacts at a pose (``OwnTerms``).
    """
    angle, w = snap[:, 0], snap[:, 5]
    vwx, vwy = snap[:, 3], snap[:, 4]
    co, si = cos_sin(angle)
    # Body-frame velocity of the centre of mass.
    vx = co * vwx + si * vwy
    vy = co * vwy - si * vwx
    vl, vr = k["radius"] * wl, k["radius"] * wr
    eps2, zeros = k["eps2"], np.zeros(len(w))
    mine: list[tuple[int, list[ContactTerms]]] = []
    if own_terms is not None:
        for i in own:
            terms = own_terms(i, (float(snap[i, 1]), float(snap[i, 2])),
                              (float(co[i]), float(si[i])))
            if terms is not None:
                mine.append((i, terms))

    def sums_at(ux: FloatArray, uy: FloatArray, uw: FloatArray) -> StepSums:
        sums = step_sums(ux, uy, uw, vl, vr, eps2, k.flat, np.sqrt, zeros)
        if not mine:
            return sums
        columns = [np.array(v, dtype=np.float64) for v in sums]
        for i, terms in mine:
            one = step_sums(float(ux[i]), float(uy[i]), float(uw[i]), float(vl[i]),
                            float(vr[i]), float(eps2[i]), terms, math.sqrt, 0.0)
            for column, value in zip(columns, one, strict=True):
                column[i] = value
        return StepSums(*columns)

    mass, inertia = k["mass"], k["inertia"]
    # The step is taken in the frame the body has at its end (turned by r dt).
    ct, st = cos_sin(w * dt)
    qx, qy = ct * vx + st * vy, ct * vy - st * vx
    fx, fy, tq = implicit_wrench(sums_at(vx, vy, w), mass, inertia, dt, qx - vx, qy - vy)
    for _ in range(RELINEARISATIONS):
        # Relinearise at the step's end velocity, as the physics backend does.
        ex, ey, ew = qx + dt * fx / mass, qy + dt * fy / mass, w + dt * tq / inertia
        fx, fy, tq = implicit_wrench(sums_at(ex, ey, ew), mass, inertia, dt, qx - ex,
                                     qy - ey, w - ew)
    co, si = co * ct - si * st, si * ct + co * st
    return co * fx - si * fy, si * fx + co * fy, tq
