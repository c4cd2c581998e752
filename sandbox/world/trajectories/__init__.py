"""Reference trajectories: a position, its tangent heading and the derivatives controllers need.

Every trajectory is built from a level's trajectory spec (``sandbox.world.level``) with
:func:`make_trajectory` and answers :meth:`Trajectory.sample` at any time, as a pure
function of ``t``: no state changes between calls, so controllers may sample any time in
any order and runs stay deterministic.

The reference is a unicycle whose heading is the path tangent, so from the time
derivatives of (x_d, y_d) (De Luca, Oriolo, Samson 1998; the paper's eq. 10-11, checked
in docs/paper.md, first strategy):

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

from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from sandbox.world.errors import UnknownNameError
from sandbox.world.level import TrajectorySpec
from sandbox.world.trajectories.base import FloatArray, Trajectory
from sandbox.world.trajectories.circle import CircleReference
from sandbox.world.trajectories.figure_eight import FigureEightReference
from sandbox.world.trajectories.line import LineReference
from sandbox.world.trajectories.spline import SplineReference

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


__all__ = [
    "CircleReference",
    "FigureEightReference",
    "LineReference",
    "SplineReference",
    "Trajectory",
    "make_trajectory",
    "sample_path",
]
