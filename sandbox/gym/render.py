"""A top-down picture of a level and the robot, drawn with OpenCV into a numpy array.

No pygame here: the ``human`` render mode of the environment shows
these frames in a window it opens itself. World frame: x right, y up, origin at the
arena's lower-left corner; image rows run downwards, so y is flipped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.world.level import Bump, Level, Rock
from sandbox.world.trajectories import make_trajectory, sample_path
from sandbox.world.types import Pose

Image = NDArray[np.uint8]
"""An (height, width, 3) RGB image."""

FLOOR = (236, 232, 222)
WALL = (90, 90, 90)
PATH = (70, 120, 220)
TRAIL = (220, 90, 60)
ROBOT = (40, 40, 40)
HEADING = (250, 200, 40)
REFERENCE = (30, 160, 60)
BUMP = (200, 170, 120)
ROCK = (120, 110, 100)


class TopDownRenderer:
    """Draws frames of one level; the static background is drawn once.

    Args:
        level: the level (arena, stones, trajectory, robot size).
        size_px: the image's longer side [px].
        duration_s: how much of the reference path to draw [s].
    """

    def __init__(self, level: Level, size_px: int = 480, duration_s: float | None = None) -> None:
        self.level = level
        arena = level.arena
        self.margin_px = 6
        inner = size_px - 2 * self.margin_px
        self.scale = inner / max(arena.width_m, arena.height_m)  # [px/m]
        self.width_px = round(arena.width_m * self.scale) + 2 * self.margin_px
        self.height_px = round(arena.height_m * self.scale) + 2 * self.margin_px
        duration = level.timing.duration_s if duration_s is None else duration_s
        path = sample_path(make_trajectory(level.trajectory), duration, 400)
        self._background = self._draw_background(path)

    def to_px(self, x: float, y: float) -> tuple[int, int]:
        """World point [m] to integer pixel (column, row)."""
        col = self.margin_px + x * self.scale
        row = self.height_px - self.margin_px - y * self.scale
        return round(col), round(row)

    def _points(self, xy: NDArray[np.float64]) -> NDArray[np.int32]:
        cols = self.margin_px + xy[:, 0] * self.scale
        rows = self.height_px - self.margin_px - xy[:, 1] * self.scale
        return np.stack([cols, rows], axis=1).round().astype(np.int32).reshape(-1, 1, 2)

    def _draw_background(self, path: NDArray[np.float64]) -> Image:
        img = np.empty((self.height_px, self.width_px, 3), dtype=np.uint8)
        img[:] = WALL if self.level.arena.walls else (255, 255, 255)
        top_left = self.to_px(0.0, self.level.arena.height_m)
        bottom_right = self.to_px(self.level.arena.width_m, 0.0)
        cv2.rectangle(img, top_left, bottom_right, FLOOR, thickness=-1)
        for stone in self.level.stones:
            if isinstance(stone, Bump):
                radius = max(1, round(stone.radius_m * self.scale))
                cv2.circle(img, self.to_px(stone.x_m, stone.y_m), radius, BUMP, -1, cv2.LINE_AA)
        cv2.polylines(img, [self._points(path)], False, PATH, 1, cv2.LINE_AA)
        return img

    def frame(
        self,
        pose: Pose,
        reference: tuple[float, float] | None = None,
        trail: Sequence[tuple[float, float]] = (),
        rocks: Sequence[Pose] = (),
    ) -> Image:
        """One frame: the robot at ``pose``, the reference point, the trail and the rocks.

        Args:
            pose: the robot's true pose (geometric centre) [m, m, rad].
            reference: the reference point (x, y) [m].
            trail: earlier robot positions (x, y) [m], oldest first.
            rocks: current rock poses, in the order of the level's rocks.
        """
        img = self._background.copy()
        rock_specs = [s for s in self.level.stones if isinstance(s, Rock)]
        for spec, rock in zip(rock_specs, rocks, strict=False):
            radius = max(1, round(spec.radius_m * self.scale))
            cv2.circle(img, self.to_px(rock.x, rock.y), radius, ROCK, -1, cv2.LINE_AA)
        if len(trail) > 1:
            pts = self._points(np.asarray(trail, dtype=np.float64))
            cv2.polylines(img, [pts], False, TRAIL, 1, cv2.LINE_AA)
        if reference is not None:
            cv2.circle(img, self.to_px(*reference), 4, REFERENCE, -1, cv2.LINE_AA)
        robot = self.level.robot
        half_l, half_w = robot.length_m / 2, robot.width_m / 2
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        body = np.array(
            [(half_l, half_w), (-half_l, half_w), (-half_l, -half_w), (half_l, -half_w)]
        )
        world = np.column_stack(
            [pose.x + c * body[:, 0] - s * body[:, 1], pose.y + s * body[:, 0] + c * body[:, 1]]
        )
        cv2.fillPoly(img, [self._points(world)], ROBOT, cv2.LINE_AA)
        nose = (pose.x + c * half_l, pose.y + s * half_l)
        cv2.line(img, self.to_px(pose.x, pose.y), self.to_px(*nose), HEADING, 2, cv2.LINE_AA)
        return img
