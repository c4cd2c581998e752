"""Terrain patches: floor regions whose friction differs from the robot's defaults.

A level's ``[[terrain]]`` tables each give a simple polygon (``points_m``, world frame,
at least three corners, no crossing edges) and any of ``mu_long``, ``mu_lat`` and
``rolling_resistance``. A track contact standing on a patch takes that patch's values;
a value the patch leaves unset is the robot's own (``[robot]``). Where patches overlap,
the one listed later wins outright: its unset values are the robot's, not those of the
patch beneath it (a patch is a floor covering laid on top of the others).

The lookup (``TerrainMap.coefficients``) runs once per physics step for every contact
point, so it is vectorised and mostly answered by a raster: the patches' bounding box is
cut into about ``GRID_CELLS`` square cells (1 cm over the whole arena), each holding the
patch of its centre, or "exact" when a boundary comes near enough to pass through it.
When no contact stands in such a cell (most steps), a lookup is a few array operations
(6-8 us for 8-64 contacts, ``benchmarks/test_bench_terrain.py``); otherwise every point
takes the crossing-number test (Shimrat 1962, "Algorithm 112: position of point relative
to polygon", CACM 5(8); the form of Franklin's ``pnpoly``) against every edge at once
(10-20 us). Both give the same answer, so the raster changes speed, never results. A
point exactly on an edge belongs to one side by the half-open rule of that test (an edge
counts when it spans ``[y0, y1)``): deterministic, though not symmetric.

With no patches the lookup returns cached read-only arrays of the robot's values.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, field_validator

from sandbox.world.robot import RobotSpec

Point = tuple[float, float]

GRID_CELLS = 65536
"""Cells of the raster that answers most lookups without the exact test (about 1 cm
cells over the whole arena)."""

FloatArray = NDArray[np.float64]


class TerrainPatch(BaseModel):
    """A floor patch with its own friction; unset values are the robot's, a later patch wins.

    A track contact on the patch takes its values. Where patches overlap, the later one
    wins outright (its unset values are the robot's). Plots, the play window and the
    camera tint a patch by its mean friction.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field("", description='Label for plots and the legend (e.g. "tile").')
    points_m: list[Point] = Field(
        min_length=3,
        description=(
            "Corners of a simple polygon in world coordinates [m], in order (either "
            "direction); at least 3, no crossing or touching edges, inside the arena. "
            "The last point may repeat the first."
        ),
    )
    mu_long: float | None = Field(
        None,
        ge=0,
        description="Longitudinal friction coefficient on the patch [-]; unset: the robot's.",
    )
    mu_lat: float | None = Field(
        None, ge=0, description="Lateral friction coefficient on the patch [-]; unset: the robot's."
    )
    rolling_resistance: float | None = Field(
        None,
        ge=0,
        description="Rolling resistance coefficient f_r on the patch [-]; unset: the robot's.",
    )

    @field_validator("points_m")
    @classmethod
    def _check_simple_polygon(cls, points: list[Point]) -> list[Point]:
        if len(points) > 3 and points[-1] == points[0]:
            points = points[:-1]  # still 3 or more: pydantic checked the length first
        for value in (c for p in points for c in p):
            if not np.isfinite(value):
                raise ValueError(f"corner coordinates must be finite (got {value})")
        problem = polygon_problem(np.asarray(points, dtype=np.float64))
        if problem:
            raise ValueError(problem)
        return points

    def coefficient_tuple(self, robot: RobotSpec) -> tuple[float, float, float]:
        """(mu_long, mu_lat, rolling_resistance) on this patch, unset ones from ``robot``."""
        return (
            robot.mu_long if self.mu_long is None else self.mu_long,
            robot.mu_lat if self.mu_lat is None else self.mu_lat,
            robot.rolling_resistance
            if self.rolling_resistance is None
            else self.rolling_resistance,
        )


# --------------------------------------------------------------------------- appearance

TINT_STOPS: tuple[tuple[float, tuple[float, float, float]], ...] = (
    (0.0, (0.80, 0.90, 0.98)),  # ice: pale blue
    (0.5, (0.87, 0.87, 0.85)),  # polished tile: neutral
    (1.0, (0.74, 0.61, 0.52)),  # carpet: warm brown
)
"""Friction [-] -> floor tint (red, green, blue) [0-1], linear between the stops and
constant beyond them. The tints are pale (channels within 0.22 of each other) so a
patch never looks like the camera's saturated plate."""


def friction_tint(mu: float) -> tuple[float, float, float]:
    """The floor tint (red, green, blue) [0-1] of friction ``mu`` [-] (``TINT_STOPS``).

    >>> friction_tint(0.5)
    (0.87, 0.87, 0.85)
    >>> friction_tint(3.0) == friction_tint(1.0)
    True
    """
    stops = TINT_STOPS
    if mu <= stops[0][0]:
        return stops[0][1]
    for (m0, c0), (m1, c1) in itertools.pairwise(stops):
        if mu <= m1:
            f = (mu - m0) / (m1 - m0)
            r, g, b = (a + f * (z - a) for a, z in zip(c0, c1, strict=True))
            return (r, g, b)
    return stops[-1][1]


def patch_tint(patch: TerrainPatch, robot: RobotSpec) -> tuple[float, float, float]:
    """A patch's tint (red, green, blue) [0-1], by the mean of its mu_long and mu_lat."""
    mu_long, mu_lat, _ = patch.coefficient_tuple(robot)
    return friction_tint(0.5 * (mu_long + mu_lat))


def patch_label(patch: TerrainPatch, robot: RobotSpec, index: int) -> str:
    """A legend entry: the patch's name (or ``terrain[i]``) and its friction."""
    mu_long, mu_lat, _ = patch.coefficient_tuple(robot)
    name = patch.name or f"terrain[{index}]"
    mu = f"mu {mu_long:g}" if mu_long == mu_lat else f"mu {mu_long:g} / {mu_lat:g} (long / lat)"
    return f"{name}: {mu}"


# --------------------------------------------------------------------------- geometry


def polygon_area(points: FloatArray) -> float:
    """Signed area of a polygon by the shoelace formula [m^2] (> 0: counter-clockwise).

    >>> polygon_area(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]))
    1.0
    """
    x, y = points[:, 0], points[:, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _orient(a: FloatArray, b: FloatArray, c: FloatArray) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _on_segment(a: FloatArray, b: FloatArray, p: FloatArray) -> bool:
    return bool(
        min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])
    )


def segments_touch(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> bool:
    """Whether the closed segments ab and cd share a point (crossing, touching, overlapping)."""
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and (
        (o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)
    ):
        return True
    return (
        (o1 == 0 and _on_segment(a, b, c))
        or (o2 == 0 and _on_segment(a, b, d))
        or (o3 == 0 and _on_segment(c, d, a))
        or (o4 == 0 and _on_segment(c, d, b))
    )


def polygon_problem(points: FloatArray) -> str:
    """Why ``points`` (n x 2, n >= 3, open) is not a simple polygon, or '' if it is one.

    Simple: no repeated corner, no two edges sharing a point other than the common corner
    of neighbours, and neighbours not folding back along each other (which also rules out
    a polygon of zero area). The check is O(n^2) and runs once, when the level is read.
    """
    n = len(points)
    for i in range(n):
        for j in range(i + 1, n):
            if points[i, 0] == points[j, 0] and points[i, 1] == points[j, 1]:
                return f"corners {i} and {j} are the same point {tuple(points[i].tolist())}"
    for i in range(n):
        a, b = points[i], points[(i + 1) % n]
        for j in range(i + 1, n):
            c, d = points[j], points[(j + 1) % n]
            neighbours = j == i + 1 or (i == 0 and j == n - 1)
            if neighbours:
                # They share one corner; they must not run back along each other.
                shared, p, q = (b, a, d) if j == i + 1 else (a, b, c)
                if _orient(p, shared, q) == 0.0 and np.dot(p - shared, q - shared) > 0.0:
                    return f"edges {i} and {j} fold back along each other (a spike of zero width)"
                continue
            if segments_touch(a, b, c, d):
                return f"the polygon is not simple: edges {i} and {j} cross or touch"
    return ""


# --------------------------------------------------------------------------- lookup


class _LevelLike(Protocol):
    """What ``TerrainMap.from_level`` reads of a level (``sandbox.world.level.Level``)."""

    @property
    def robot(self) -> RobotSpec: ...

    @property
    def terrain(self) -> Sequence[TerrainPatch]: ...


class TerrainMap:
    """Friction coefficients at world points: the patches of a level over the robot's values.

    Args:
        patches: the level's patches, in file order (a later one wins where they overlap).
        robot: the robot whose coefficients apply off every patch and fill a patch's unset
            values.
    """

    def __init__(self, patches: Sequence[TerrainPatch], robot: RobotSpec) -> None:
        self.patches: tuple[TerrainPatch, ...] = tuple(patches)
        self.defaults: tuple[float, float, float] = (
            robot.mu_long,
            robot.mu_lat,
            robot.rolling_resistance,
        )
        # Column 0: off every patch; column p + 1: patch p.
        table = [self.defaults] + [p.coefficient_tuple(robot) for p in self.patches]
        self._table = np.ascontiguousarray(np.array(table, dtype=np.float64).T)  # (3, P + 1)
        self._cached: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}
        if not self.patches:
            return
        polys = [np.asarray(p.points_m, dtype=np.float64) for p in self.patches]
        self._box_lo = np.min([poly.min(axis=0) for poly in polys], axis=0)  # all patches [m]
        self._box_hi = np.max([poly.max(axis=0) for poly in polys], axis=0)
        start = np.vstack(polys)
        end = np.vstack([np.roll(poly, -1, axis=0) for poly in polys])
        # Per edge (E edges in all): the crossing test counts an edge when the point's y
        # lies in [min(y0, y1), max(y0, y1)) and the point is left of the edge there.
        self._y_lo = np.minimum(start[:, 1], end[:, 1])
        self._y_hi = np.maximum(start[:, 1], end[:, 1])
        self._x0 = start[:, 0]
        self._y0 = start[:, 1]
        dy = end[:, 1] - start[:, 1]
        # dx/dy; a horizontal edge never spans a point's y, so its slope is never used.
        safe_dy = np.where(dy != 0.0, dy, 1.0)
        self._slope = np.where(dy != 0.0, (end[:, 0] - start[:, 0]) / safe_dy, 0.0)
        # (E, P): edge e belongs to patch p; crossings @ membership counts per patch.
        owner = np.repeat(np.arange(len(polys)), [len(poly) for poly in polys])
        self._membership = (owner[:, None] == np.arange(len(polys))[None, :]).astype(np.float64)
        self._rank = np.arange(1.0, len(polys) + 1.0)  # the table column of each patch
        self._build_grid(start, end)

    def _build_grid(self, start: FloatArray, end: FloatArray) -> None:
        """A raster of the table column over the patches' bounding box, for the fast path.

        A cell whose centre lies farther than 0.75 cell sizes from every edge (beyond its
        circumradius, h / sqrt(2)) holds no boundary, so every point in it has the column
        of its centre; the other cells hold -1 and send the lookup to the exact test.
        Two rings of cells around the box lie off every patch; points beyond the grid are
        clamped into them.
        """
        extent = self._box_hi - self._box_lo
        cell = max(math.sqrt(extent[0] * extent[1] / GRID_CELLS), 1e-4)  # [m]
        self._origin = self._box_lo - 2.0 * cell
        shape = np.ceil(extent / cell).astype(np.intp) + 4
        self._inv_cell = 1.0 / cell
        self._grid_max = shape - 1
        self._strides = np.array([shape[1], 1], dtype=np.intp)
        i, j = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
        centres = self._origin + (np.column_stack([i.ravel(), j.ravel()]) + 0.5) * cell
        near_edge = np.zeros(len(centres), dtype=bool)
        reach2 = (0.75 * cell) ** 2
        for a, b in zip(start, end, strict=True):
            d = b - a
            t = np.clip((centres - a) @ d / float(d @ d), 0.0, 1.0)
            gap = centres - a - t[:, None] * d
            near_edge |= np.einsum("ij,ij->i", gap, gap) <= reach2
        columns = np.concatenate(
            [self._exact_columns(centres[k : k + 8192]) for k in range(0, len(centres), 8192)]
        )
        self._grid = np.where(near_edge, -1, columns).astype(np.intp)  # flat, row-major

    @classmethod
    def from_level(cls, level: _LevelLike) -> TerrainMap:
        """The terrain of ``level``: its ``[[terrain]]`` patches over its robot's values."""
        return cls(level.terrain, level.robot)

    @property
    def empty(self) -> bool:
        """True when there are no patches (every point takes the robot's values)."""
        return not self.patches

    def patch_index(self, xy: FloatArray) -> NDArray[np.intp]:
        """The patch each point stands on: its index in ``patches``, or -1 for none.

        Args:
            xy: world points, shape (n, 2) [m].

        Returns:
            Shape (n,); where patches overlap, the highest (latest) index.
        """
        return self._columns_of(xy) - 1

    def _columns_of(self, xy: FloatArray) -> NDArray[np.intp]:
        """The table column of each point: 0 on no patch, p + 1 on patch p (the latest).

        From the raster when no point lies in a cell a boundary crosses, else exact.
        """
        n = xy.shape[0]
        if not self.patches or n == 0:
            return np.zeros(n, dtype=np.intp)
        cell = ((xy - self._origin) * self._inv_cell).astype(np.intp)
        np.minimum(np.maximum(cell, 0, out=cell), self._grid_max, out=cell)  # clamp to grid
        columns: NDArray[np.intp] = self._grid.take(cell @ self._strides)
        if columns.min() >= 0:
            return columns
        return self._exact_columns(xy)

    def _exact_columns(self, xy: FloatArray) -> NDArray[np.intp]:
        """``_columns_of`` by the crossing test against every edge at once."""
        px, py = xy[:, 0:1], xy[:, 1:2]  # (n, 1) against the edges (E,)
        crosses = (
            (py >= self._y_lo) & (py < self._y_hi) & (px < self._x0 + (py - self._y0) * self._slope)
        )
        inside = (crosses @ self._membership) % 2.0  # (n, P): odd crossings: inside
        columns: NDArray[np.intp] = (inside * self._rank).max(axis=1).astype(np.intp)
        return columns

    def coefficients(self, xy: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Friction at world points.

        Args:
            xy: world points, shape (n, 2) [m] (the track contact points).

        Returns:
            (mu_long [-], mu_lat [-], rolling_resistance [-]), each of shape (n,): the
            values of the patch each point stands on (unset ones and points on no patch:
            the robot's). With no patches the arrays are cached and read-only.
        """
        n = xy.shape[0]
        if not self.patches:
            cached = self._cached.get(n)
            if cached is None:
                arrays = tuple(np.full(n, value) for value in self.defaults)
                for array in arrays:
                    array.flags.writeable = False
                cached = self._cached[n] = (arrays[0], arrays[1], arrays[2])
            return cached
        mu_long, mu_lat, rolling = self._table.take(self._columns_of(xy), axis=1)
        return mu_long, mu_lat, rolling
