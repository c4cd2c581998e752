"""The track friction of many robots on flat ground at once, with numpy.

This is the ``physics`` backend's per-contact recipe (``sandbox.backends.physics``: the
regularised Coulomb friction of every contact and the rolling resistance of every track,
summed into one force and one torque), vectorised over robots: the same operations in the
same order on (R,) arrays, so every robot gets the very bits the single-robot backend
computes. Robots with a bump under a track take the backend's own ``track_wrench``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sandbox.sim.drive import lag_factor
from sandbox.world.robot import RobotSpec

FloatArray = NDArray[np.float64]

_COLUMNS = ("c", "cgx", "cgy", "mux", "muy", "eps2", "inv_eps", "rr_l", "rr_r", "arm_l",
            "arm_r", "radius", "lag", "wmax", "top_speed")


def robot_constants(spec: RobotSpec, dt: float) -> dict[str, float | list[float]]:
    """One robot's constants of the friction step, as the physics backend derives them."""
    layout = spec.contact_layout()
    n = spec.contacts_per_track
    loads = [float(f) for f in layout.loads_n]
    eps = spec.slip_epsilon_mps
    c, cgy = spec.half_gauge_m, spec.com_offset_y_m
    return {
        "c": c, "cgx": spec.com_offset_x_m, "cgy": cgy,
        "mux": spec.mu_long, "muy": spec.mu_lat,
        "eps2": eps * eps, "inv_eps": 1.0 / eps,
        "rr_l": spec.rolling_resistance * math.fsum(loads[:n]),
        "rr_r": spec.rolling_resistance * math.fsum(loads[n:]),
        "arm_l": c - cgy, "arm_r": c + cgy,
        "radius": spec.wheel_radius_m,
        "lag": lag_factor(dt, spec.wheel_time_constant_s),
        "wmax": spec.max_wheel_speed_radps,
        "top_speed": spec.max_track_speed_mps,
        "xs": [float(x) for x in layout.x_m[:n]],
        "nl": loads[:n],
        "nr": loads[n:],
    }


@dataclass(slots=True)
class Constants:
    """Per-robot constants, each an (R,) array (contact rows are (R, n)); rows are updatable."""

    values: dict[str, FloatArray] = field(default_factory=dict)

    @classmethod
    def of(cls, specs: Sequence[RobotSpec], dt: float) -> Constants:
        """The constants of ``specs``, one row per robot."""
        rows = [robot_constants(s, dt) for s in specs]
        return cls({key: np.array([r[key] for r in rows], dtype=np.float64)
                    for key in (*_COLUMNS, "xs", "nl", "nr")})

    def set_row(self, i: int, spec: RobotSpec, dt: float) -> None:
        """Replace robot ``i``'s constants by those of ``spec``."""
        for key, value in robot_constants(spec, dt).items():
            self.values[key][i] = value

    def __getitem__(self, key: str) -> FloatArray:
        return self.values[key]


def tanh(x: FloatArray) -> FloatArray:
    """``tanh`` element by element with the C library's ``math.tanh``, as the physics backend.

    numpy's own SIMD ``tanh`` differs from it in the last bit for about a third of the
    arguments; a robot pressed flat against a wall turns such a difference into a
    visible one, so the batch uses the very same function.
    """
    return np.fromiter(map(math.tanh, x.ravel().tolist()), np.float64, x.size).reshape(x.shape)


def flat_wrench(
    k: Constants, vx: FloatArray, vy: FloatArray, w: FloatArray, vl: FloatArray, vr: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Track force (body frame) [N] and torque about the CoG [N m] of every robot, flat ground.

    Args:
        k: the robots' constants.
        vx: body-frame surge of each geometric centre [m/s].
        vy: body-frame sway [m/s].
        w: yaw rates [rad/s].
        vl: left belt speeds R W_l [m/s].
        vr: right belt speeds R W_r [m/s].
    """
    c, cgx, mux, muy = k["c"], k["cgx"], k["mux"], k["muy"]
    eps2, inv_eps = k["eps2"], k["inv_eps"]
    xs, nl, nr = k["xs"], k["nl"], k["nr"]
    n = vx.shape[0]
    ul = vx - w * c  # along-track velocity of the left track's points
    ur = vx + w * c
    sxl = ul - vl  # longitudinal slip, shared along a track
    sxr = ur - vr
    al = sxl * sxl + eps2
    ar = sxr * sxr + eps2
    zeros = np.zeros(n)
    gl = gr = hy = hm = zeros  # 0 + x is x: the same sums as the physics backend
    sqrt = np.sqrt
    for j in range(xs.shape[1]):
        xk = xs[:, j]
        sy = vy + w * xk  # lateral slip, the same on both tracks
        q = sy * sy
        g = nl[:, j] / sqrt(al + q)
        h = nr[:, j] / sqrt(ar + q)
        gl = gl + g
        gr = gr + h
        g = (g + h) * sy
        hy = hy + g
        hm = hm + g * xk
    t = tanh(np.concatenate([ul * inv_eps, ur * inv_eps]))
    fl = -mux * sxl * gl - k["rr_l"] * t[:n]
    fr = -mux * sxr * gr - k["rr_r"] * t[n:]
    fx = fl + fr
    fy = -muy * hy
    tq = -muy * hm - cgx * fy - k["arm_l"] * fl + k["arm_r"] * fr
    return fx, fy, tq
