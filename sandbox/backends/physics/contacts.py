"""The contacts the friction step sums over: the track samples, and pivots on bumps.

The sample points and their loads come from ``RobotSpec.contact_layout`` (equal segments
of each track's contact patch, loads from statics with lift-off). Each contact carries
its own friction coefficients, so where the ground differs under the robot (a terrain
patch, a stone's tape) only the coefficient arrays change.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sandbox.backends.physics.bumps import Pivot, bumps_under_tracks, track_pivots
from sandbox.backends.physics.friction import ContactTerms
from sandbox.world.level import Bump
from sandbox.world.robot import RobotSpec
from sandbox.world.terrain import TerrainMap

FloatArray = NDArray[np.float64]


class Layout:
    """A robot's sample contacts as plain floats, with the per-track load sums.

    Attributes:
        x: contact x about the geometric centre [m] (left track first).
        y: contact y [m].
        side: 0 left, 1 right.
        loads: normal loads [N].
        side_loads: the left and right tracks' total loads [N].
    """

    def __init__(self, spec: RobotSpec) -> None:
        layout = spec.contact_layout()
        self.x = [float(v) for v in layout.x_m]
        self.y = [float(v) for v in layout.y_m]
        self.side = [int(v) for v in layout.side]
        self.loads = [float(v) for v in layout.loads_n]
        n = spec.contacts_per_track
        self.side_loads = (math.fsum(self.loads[:n]), math.fsum(self.loads[n:]))


def contact_terms(
    spec: RobotSpec,
    layout: Layout,
    mu_long: Sequence[float],
    mu_lat: Sequence[float],
    roll: Sequence[float],
    pivots: Sequence[Pivot] = (),
) -> list[ContactTerms]:
    """The step's contacts: every sample with its own coefficients, then the pivots.

    A track resting on a bump keeps 1 - q of each sample's load and puts q of its load on
    the pivot (``bumps``), which grips with the robot's coefficients times the bump's
    friction scale.

    Args:
        spec: the robot (its centre of mass offset and coefficients for the pivots).
        layout: its sample contacts (:class:`Layout`).
        mu_long: longitudinal friction per sample [-].
        mu_lat: lateral friction per sample [-].
        roll: rolling resistance coefficient per sample [-].
        pivots: where tracks rest on bumps (``bumps.track_pivots``).
    """
    cgx, cgy = spec.com_offset_x_m, spec.com_offset_y_m
    keep = [1.0, 1.0]
    for pivot in pivots:
        keep[pivot.side] = 1.0 - pivot.fraction
    terms = []
    for k, (x, y, side, load) in enumerate(
        zip(layout.x, layout.y, layout.side, layout.loads, strict=True)
    ):
        n = load * keep[side]
        terms.append(
            ContactTerms(
                x - cgx, y - cgy, side, n * mu_long[k], n * mu_lat[k], n * roll[k], 0.0, 0.0
            )
        )
    for pivot in pivots:
        n = pivot.fraction * layout.side_loads[pivot.side]
        grip = n * pivot.grip
        terms.append(
            ContactTerms(
                pivot.x - cgx,
                pivot.y - cgy,
                pivot.side,
                grip * spec.mu_long,
                grip * spec.mu_lat,
                n * spec.rolling_resistance,
                pivot.push_x,
                pivot.push_y,
            )
        )
    return terms


def robot_coefficients(spec: RobotSpec, count: int) -> tuple[list[float], list[float], list[float]]:
    """The robot's own mu_long, mu_lat and rolling resistance for ``count`` contacts."""
    return ([spec.mu_long] * count, [spec.mu_lat] * count, [spec.rolling_resistance] * count)


def world_points(
    layout: Layout, position: tuple[float, float], rotation: tuple[float, float]
) -> FloatArray:
    """The sample contacts in world coordinates, (K, 2) [m]."""
    px, py = position
    co, si = rotation
    x = np.array(layout.x)
    y = np.array(layout.y)
    return np.column_stack([px + co * x - si * y, py + si * x + co * y])


def pose_terms(
    spec: RobotSpec,
    layout: Layout,
    terrain: TerrainMap,
    coefficients: tuple[list[float], list[float], list[float]],
    bumps: list[Bump],
    position: tuple[float, float],
    rotation: tuple[float, float],
) -> list[ContactTerms] | None:
    """The contacts of a robot at a pose: each sample's terrain, pivots where it rests.

    ``None`` when they are the flat-ground contacts (no terrain patches and no track
    resting on a bump): the step then takes the factored flat sums.

    Args:
        spec: the robot.
        layout: its sample contacts.
        terrain: the level's terrain patches.
        coefficients: the robot's own (mu_long, mu_lat, rolling resistance) per sample.
        bumps: the bumps the footprint overlaps.
        position: the geometric centre (x, y) [m] (world frame).
        rotation: (cos theta, sin theta) of the heading [-].
    """
    if not terrain.empty:
        mu_long, mu_lat, roll = terrain.coefficients(world_points(layout, position, rotation))
        coefficients = (mu_long.tolist(), mu_lat.tolist(), roll.tolist())
    near = bumps_under_tracks(spec, bumps, position, rotation) if bumps else []
    pivots = track_pivots(spec, near, position, rotation, layout.side_loads) if near else []
    if terrain.empty and not pivots:
        return None
    return contact_terms(spec, layout, *coefficients, pivots)
