"""One robot's world of a batch: its own pymunk space with its walls, rocks and bumps.

A world is built exactly as the ``physics`` backend builds its space (``new_space``,
``add_robot``, ``add_walls``, ``add_rock``, ``add_bump_sensor``, the same callbacks), so a
robot stepped in its world moves as a single-robot run does. Worlds never share a shape:
no pair of shapes of two worlds is ever tested for collision.

While the robot is far from everything in its world (``World.clear``), the batch moves its
body out of the world into one shared space of bare bodies that pymunk steps in one call
(``sandbox.tools.batch.physics``): a body without shapes and without contacts is
integrated the same, bit for bit, in any space.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sandbox.backends.physics import (
    add_robot,
    add_stones,
    add_walls,
    new_space,
    rock_poses,
    track_touches,
)
from sandbox.world.errors import LevelError
from sandbox.world.level import Bump, Level, Rock
from sandbox.world.types import Pose

FloatArray = NDArray[np.float64]

CLEARANCE_M = 0.03
"""Gap kept between a robot outside its world and anything in that world, on top of the
distance it can travel before the next check [m]."""


class World:
    """One robot's own pymunk space (module docstring).

    Args:
        level: the robot's level.
        pose: the robot's start pose.
    """

    def __init__(self, level: Level, pose: Pose) -> None:
        self.level = level
        spec = level.robot
        self.bumps = [s for s in level.stones if isinstance(s, Bump)]
        self.rock_specs = [s for s in level.stones if isinstance(s, Rock)]
        self.reach_m = math.hypot(0.5 * spec.length_m, 0.5 * spec.width_m)
        space = new_space()
        body, shape = add_robot(space, spec, pose)
        add_walls(space, level.arena)
        rock_bodies, bump_index = add_stones(space, level.stones)
        touching, on_bumps = track_touches(space, bump_index)
        self.space, self.body, self.shape = space, body, shape
        self.rock_bodies = rock_bodies
        self.moving_rocks = [b for b in rock_bodies if b is not None]
        self.touching, self.on_bumps = touching, on_bumps
        self.inside = True
        """Whether the robot's body is in this world (else in the batch's shared space)."""

    def rock_poses(self) -> list[Pose]:
        """The rocks' current poses, in the order of the level's stone list."""
        return rock_poses(self.rock_specs, self.rock_bodies)

    def clear(self, x: float, y: float, travel_m: float) -> bool:
        """Whether the robot at (x, y) stays clear of everything in its world.

        True when its bounding circle, grown by ``travel_m`` (how far it can move before
        the next check) and ``CLEARANCE_M``, touches no wall, rock or bump, no rock moves
        and no contact or bump overlap is still open: then the robot can leave its world
        without changing anything that happens in it.
        """
        if self.touching or self.on_bumps:
            return False
        for rock in self.moving_rocks:
            vx, vy = rock.velocity
            if vx != 0.0 or vy != 0.0 or rock.angular_velocity != 0.0:
                return False
        reach = self.reach_m + travel_m + CLEARANCE_M
        arena = self.level.arena
        if arena.walls and (
            x - reach < 0.0
            or y - reach < 0.0
            or x + reach > arena.width_m
            or y + reach > arena.height_m
        ):
            return False
        for bump in self.bumps:
            if math.hypot(x - bump.x_m, y - bump.y_m) < reach + bump.radius_m:
                return False
        for spec, pose in zip(self.rock_specs, self.rock_poses(), strict=True):
            if math.hypot(x - pose.x, y - pose.y) < reach + spec.radius_m:
                return False
        return True

    def leave(self) -> None:
        """Take the robot's body and shape out of the world (the caller adds the body elsewhere)."""
        self.space.remove(self.shape, self.body)
        self.inside = False

    def enter(self) -> None:
        """Put the robot's body (already out of the shared space) and shape back in the world."""
        self.space.add(self.body, self.shape)
        self.inside = True


class Obstacles:
    """What every robot's world holds, as arrays over robots, for the placement test.

    The walls of each arena and the circles of its bumps and immovable rocks (padded to the
    same count with circles that reach nowhere); worlds with movable rocks are flagged and
    tested one by one (``World.clear``).
    """

    def __init__(self, worlds: Sequence[World]) -> None:
        n = len(worlds)
        levels = [w.level for w in worlds]
        self.walls = np.array([lv.arena.walls for lv in levels])
        self.width = np.array([lv.arena.width_m for lv in levels])
        self.height = np.array([lv.arena.height_m for lv in levels])
        self.reach = np.array([w.reach_m for w in worlds])
        self.movable = np.array([bool(w.moving_rocks) for w in worlds])
        circles = [
            [(s.x_m, s.y_m, s.radius_m) for s in w.bumps]
            + [(s.x_m, s.y_m, s.radius_m) for s in w.rock_specs if s.mass_kg == 0.0]
            for w in worlds
        ]
        m = max((len(c) for c in circles), default=0)
        self.circles = np.full((n, m, 3), [np.inf, np.inf, 0.0])
        for i, c in enumerate(circles):
            if c:
                self.circles[i, : len(c)] = c

    def clear(self, x: FloatArray, y: FloatArray, travel: FloatArray) -> NDArray[np.bool_]:
        """Per robot: whether it stays clear of its arena's walls and stones (``World.clear``)."""
        reach = self.reach + travel + CLEARANCE_M
        near = self.walls & (
            (x - reach < 0.0)
            | (y - reach < 0.0)
            | (x + reach > self.width)
            | (y + reach > self.height)
        )
        if self.circles.shape[1]:
            c = self.circles
            gap = np.hypot(x[:, None] - c[:, :, 0], y[:, None] - c[:, :, 1])
            near |= (gap < reach[:, None] + c[:, :, 2]).any(axis=1)
        return ~near


def check_compatible(levels: Sequence[Level], first: Level | None = None) -> None:
    """Reject levels that cannot share a batch (physics rate, contacts per track)."""
    first = first or levels[0]
    for i, level in enumerate(levels):
        for what, a, b in (
            ("timing.physics_hz", level.timing.physics_hz, first.timing.physics_hz),
            (
                "robot.contacts_per_track",
                level.robot.contacts_per_track,
                first.robot.contacts_per_track,
            ),
        ):
            if a != b:
                raise LevelError(
                    f"<batch level {i}>",
                    what,
                    f"every level of a batch must have the same {what} ({b!r}), got {a!r}",
                )
