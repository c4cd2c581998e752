"""Checks of a level's layout that need geometry: the start pose and the robot's scale.

The level schema (``sandbox.world.level``) calls these from its validator, so a level
whose robot starts inside a rock or across a wall, or whose robot is far outside the
scale the simulation is made for (``sandbox.world.limits``), is refused when it loads.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from sandbox.world import limits
from sandbox.world.robot import RobotSpec


def start_problem(
    pose: tuple[float, float, float], robot: RobotSpec, arena: Any, stones: Iterable[Any]
) -> str | None:
    """Why the robot's footprint at ``pose`` crosses a wall or overlaps a rock, or None.

    Args:
        pose: the start (x [m], y [m], theta [rad]) of the robot's geometric centre.
        robot: the robot (its footprint is ``length_m`` x ``width_m``).
        arena: the level's arena (``width_m``, ``height_m``, ``walls``).
        stones: the level's stones; those of kind ``rock`` (``x_m``, ``y_m``,
            ``radius_m``) are solid.

    >>> from sandbox.world.robot import RP6
    >>> from types import SimpleNamespace as NS
    >>> arena = NS(width_m=2.4, height_m=2.7, walls=True)
    >>> start_problem((1.0, 1.0, 0.0), RP6, arena, []) is None
    True
    >>> start_problem((0.05, 1.0, 0.0), RP6, arena, [])[:40]
    "the robot's footprint at (0.05, 1.0) m c"
    """
    x, y, theta = pose
    half_l, half_w = 0.5 * robot.length_m, 0.5 * robot.width_m
    c, s = math.cos(theta), math.sin(theta)
    if arena.walls:
        for bx, by in ((half_l, half_w), (half_l, -half_w), (-half_l, half_w), (-half_l, -half_w)):
            cx, cy = x + c * bx - s * by, y + s * bx + c * by
            if not (0.0 <= cx <= arena.width_m and 0.0 <= cy <= arena.height_m):
                return (
                    f"the robot's footprint at ({x}, {y}) m crosses the wall "
                    f"(corner at ({cx:.3f}, {cy:.3f}) m)"
                )
    for i, stone in enumerate(stones):
        if stone.kind != "rock":
            continue
        dx, dy = stone.x_m - x, stone.y_m - y
        bx, by = c * dx + s * dy, -s * dx + c * dy  # the rock's centre in the body frame
        nearest_x = min(max(bx, -half_l), half_l)
        nearest_y = min(max(by, -half_w), half_w)
        if math.hypot(bx - nearest_x, by - nearest_y) < stone.radius_m:
            return (
                f"the robot's footprint at ({x}, {y}) m overlaps the rock "
                f"stones[{i}] at ({stone.x_m}, {stone.y_m}) m"
            )
    return None


def robot_scale_problem(robot: RobotSpec) -> tuple[str, str] | None:
    """(key, problem) when the robot's mass or a size is outside the supported range.

    >>> from sandbox.world.robot import RP6
    >>> robot_scale_problem(RP6) is None
    True
    """
    for key, value, low, high, unit in (
        ("mass_kg", robot.mass_kg, limits.MIN_MASS_KG, limits.MAX_MASS_KG, "kg"),
        ("length_m", robot.length_m, limits.MIN_SIZE_M, limits.MAX_SIZE_M, "m"),
        ("width_m", robot.width_m, limits.MIN_SIZE_M, limits.MAX_SIZE_M, "m"),
        ("wheel_radius_m", robot.wheel_radius_m, limits.MIN_SIZE_M, limits.MAX_SIZE_M, "m"),
        ("track_gauge_m", robot.track_gauge_m, limits.MIN_SIZE_M, limits.MAX_SIZE_M, "m"),
    ):
        if not low <= value <= high:
            return f"robot.{key}", f"expected {low:g} .. {high:g} {unit} (got {value!r})"
    return None
