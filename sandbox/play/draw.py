"""Drawing the arena and the robot with pygame, in metres scaled to pixels, y up.

:class:`SceneRenderer` caches everything that does not move (floor, terrain patches,
grid, walls, bumps, the reference path: :meth:`SceneRenderer._build_static`, the one
place the background is drawn) on one surface, built once per window size; each frame
it restores from that surface only the areas drawn over in the previous frame, then
draws what moves: rocks at
their current poses, the fading trail, a ghost robot to race (faint), the reference
point, the pose estimate and the robot (tracks with moving treads, the chassis, the
plate on top). The mapping to pixels is :mod:`sandbox.play.view`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pygame

from sandbox.play.robot_shape import RobotShape
from sandbox.play.view import (
    BACKGROUND,
    BUMP_EDGE,
    BUMP_FILL,
    CHASSIS,
    ERROR_LINE,
    ESTIMATE,
    FLOOR,
    GHOST,
    GRID_MAJOR,
    GRID_MINOR,
    GRID_STEP_M,
    PLATE,
    PLATE_MARK,
    REFERENCE,
    REFERENCE_POINT,
    ROCK_EDGE,
    ROCK_FILL,
    START,
    TRACK,
    TRAIL,
    TRAIL_SEGMENTS,
    TREAD,
    TREADS_PER_TRACK,
    WALL,
    FloatArray,
    Viewport,
    blend,
    to_world,
)
from sandbox.world.level import Bump, Level, Rock
from sandbox.world.terrain import patch_tint
from sandbox.world.types import Pose


@dataclass(frozen=True, slots=True)
class SceneFrame:
    """What moves, for one frame.

    Attributes:
        pose: the robot's true pose.
        reference: the reference pose now.
        estimate: the controller's pose estimate, when it should be shown.
        rocks: the rocks' current poses, in the level's order.
        trail: the trail points, oldest first, (n, 2) [m].
        tread_phase_m: how far each track's belt has run (left, right) [m].
        ghost: the pose of a recorded run to race at this time (None: no ghost).
    """

    pose: Pose
    reference: Pose
    estimate: Pose | None
    rocks: list[Pose]
    trail: FloatArray
    tread_phase_m: tuple[float, float] = (0.0, 0.0)
    ghost: Pose | None = None


class SceneRenderer:
    """The arena view: a cached static layer and the moving things drawn over it.

    Only what moves is redrawn: each frame restores, from the static layer, the areas
    drawn over in the previous frame, then draws the moving things again and reports
    every changed area (for ``pygame.display.update``). Drawing is clipped to the scene
    rectangle, so nothing reaches the side panel.

    Args:
        level: the level shown.
        path: the reference path, (n, 2) [m].
    """

    def __init__(self, level: Level, path: FloatArray) -> None:
        self.level = level
        self.path = np.asarray(path, dtype=np.float64)
        self.shape = RobotShape(level.robot)
        self.rocks = [s for s in level.stones if isinstance(s, Rock)]
        self.bumps = [s for s in level.stones if isinstance(s, Bump)]
        self.rect = pygame.Rect(0, 0, 1, 1)
        self.view = Viewport((0, 0, 1, 1), level.arena.width_m, level.arena.height_m)
        self._static: pygame.Surface | None = None
        self._drawn: list[pygame.Rect] = []  # areas drawn over the static layer last frame
        self._full = True

    def layout(self, rect: tuple[int, int, int, int]) -> bool:
        """Fit the arena into the pixel rectangle ``rect``; True when it changed.

        A change rebuilds the static layer and makes the next frame a full redraw.
        """
        if self._static is not None and tuple(self.rect) == tuple(rect):
            return False
        arena = self.level.arena
        self.rect = pygame.Rect(rect)
        self.view = Viewport(rect, arena.width_m, arena.height_m)
        local = Viewport((0, 0, self.rect.width, self.rect.height), arena.width_m, arena.height_m)
        self._static = self._build_static(local)
        self.invalidate()
        return True

    def invalidate(self) -> None:
        """Make the next frame redraw the whole scene."""
        self._full = True
        self._drawn = []

    def covered(self, rect: pygame.Rect) -> None:
        """Note an area drawn over the scene by someone else (an overlay): restored next."""
        self._drawn.append(rect.clip(self.rect))

    def _build_static(self, view: Viewport) -> pygame.Surface:
        arena = self.level.arena
        surface = pygame.Surface(self.rect.size)
        if pygame.display.get_surface() is not None:
            surface = surface.convert()
        surface.fill(BACKGROUND)
        x0, y1 = view.point(0.0, arena.height_m)
        floor = pygame.Rect(
            round(x0),
            round(y1),
            round(view.length(arena.width_m)),
            round(view.length(arena.height_m)),
        )
        surface.fill(FLOOR, floor)
        for patch in self.level.terrain:  # tinted by friction, under the grid
            tint = tuple(round(255 * c) for c in patch_tint(patch, self.level.robot))
            corners = view.points(np.asarray(patch.points_m, dtype=np.float64)).tolist()
            pygame.draw.polygon(surface, tint, corners)
        for axis_len, other_len, vertical in (
            (arena.width_m, arena.height_m, True),
            (arena.height_m, arena.width_m, False),
        ):
            for i in range(1, int(axis_len / GRID_STEP_M + 1e-9) + 1):
                u = i * GRID_STEP_M
                if u >= axis_len - 1e-9:
                    break
                colour = GRID_MAJOR if i % 5 == 0 else GRID_MINOR
                a = view.point(u, 0.0) if vertical else view.point(0.0, u)
                b = view.point(u, other_len) if vertical else view.point(other_len, u)
                pygame.draw.line(surface, colour, a, b)
        for bump in self.bumps:
            centre = view.point(bump.x_m, bump.y_m)
            radius = max(view.length(bump.radius_m), 2.0)
            pygame.draw.circle(surface, BUMP_FILL, centre, radius)
            pygame.draw.circle(surface, BUMP_EDGE, centre, radius, 1)
            pygame.draw.circle(surface, BUMP_EDGE, centre, max(radius * 0.45, 1.0), 1)
        if len(self.path) >= 2:
            pygame.draw.aalines(surface, REFERENCE, False, view.points(self.path).tolist())
        sx, sy, _ = self.level.start_pose_rad
        pygame.draw.circle(surface, START, view.point(sx, sy), max(view.length(0.012), 2.0), 2)
        wall = max(2, round(view.length(0.012))) if arena.walls else 1
        pygame.draw.rect(surface, WALL, floor.inflate(2 * wall, 2 * wall), wall)
        return surface

    def draw(self, surface: pygame.Surface, frame: SceneFrame) -> list[pygame.Rect]:
        """Draw the scene for one frame; returns the areas of ``surface`` that changed."""
        if self._static is None:
            self.layout((0, 0, *surface.get_size()))
        assert self._static is not None
        origin = self.rect.topleft
        if self._full:
            surface.blit(self._static, origin)
            changed = [self.rect.copy()]
            self._full = False
        else:
            changed = []
            for rect in self._drawn:
                if rect.width and rect.height:
                    surface.blit(self._static, rect, rect.move(-origin[0], -origin[1]))
                    changed.append(rect)
        clip = surface.get_clip()
        surface.set_clip(self.rect)
        try:
            drawn = self._draw_moving(surface, frame)
        finally:
            surface.set_clip(clip)
        self._drawn = [r.clip(self.rect) for r in drawn]
        return changed + self._drawn

    def _draw_moving(self, surface: pygame.Surface, frame: SceneFrame) -> list[pygame.Rect]:
        view = self.view
        drawn: list[pygame.Rect] = []
        for rock, pose in zip(self.rocks, frame.rocks, strict=False):
            centre = view.point(pose.x, pose.y)
            radius = max(view.length(rock.radius_m), 2.0)
            drawn.append(pygame.draw.circle(surface, ROCK_FILL, centre, radius))
            pygame.draw.circle(surface, ROCK_EDGE, centre, radius, 2)
            if rock.mass_kg > 0.0:  # a movable rock shows its rotation
                tip = view.point(
                    pose.x + rock.radius_m * math.cos(pose.theta),
                    pose.y + rock.radius_m * math.sin(pose.theta),
                )
                pygame.draw.line(surface, ROCK_EDGE, centre, tip, 2)
        drawn.extend(self._draw_trail(surface, frame.trail))
        ref = frame.reference
        ref_px = view.point(ref.x, ref.y)
        robot_px = view.point(frame.pose.x, frame.pose.y)
        drawn.append(pygame.draw.line(surface, ERROR_LINE, robot_px, ref_px, 1))
        if frame.ghost is not None:
            drawn.append(self._draw_ghost(surface, frame.ghost))
        drawn.append(self._draw_robot(surface, frame.pose, frame.tread_phase_m))
        if frame.estimate is not None:
            est = view.points(to_world(self.shape.points[self.shape.slices[0]], frame.estimate))
            drawn.append(pygame.draw.polygon(surface, ESTIMATE, est.tolist(), 2))
        radius = max(view.length(0.014), 3.0)
        drawn.append(pygame.draw.circle(surface, REFERENCE_POINT, ref_px, radius))
        tip = view.point(ref.x + 0.05 * math.cos(ref.theta), ref.y + 0.05 * math.sin(ref.theta))
        drawn.append(pygame.draw.line(surface, REFERENCE_POINT, ref_px, tip, 2))
        return drawn

    def _draw_trail(self, surface: pygame.Surface, trail: FloatArray) -> list[pygame.Rect]:
        n = len(trail)
        if n < 2:
            return []
        px = self.view.points(trail)
        bounds = np.linspace(0, n - 1, TRAIL_SEGMENTS + 1).round().astype(int)
        drawn = []
        for i in range(TRAIL_SEGMENTS):
            lo, hi = int(bounds[i]), int(bounds[i + 1])
            if hi <= lo:
                continue
            colour = blend(FLOOR, TRAIL, (i + 1) / TRAIL_SEGMENTS)
            drawn.append(pygame.draw.lines(surface, colour, False, px[lo : hi + 1].tolist(), 2))
        return drawn

    def _draw_robot(
        self, surface: pygame.Surface, pose: Pose, phase: tuple[float, float]
    ) -> pygame.Rect:
        shape, view = self.shape, self.view
        px = view.points(to_world(shape.points, pose)).tolist()
        chassis, left, right, plate, mark = (px[s] for s in shape.slices)
        bounds = pygame.draw.polygon(surface, CHASSIS, chassis)
        bounds.union_ip(pygame.draw.polygon(surface, TRACK, left))
        bounds.union_ip(pygame.draw.polygon(surface, TRACK, right))
        if view.scale * shape.track_length / TREADS_PER_TRACK >= 4.0:  # visible at this zoom
            treads = view.points(to_world(shape.treads(phase), pose)).tolist()
            for a, b in zip(treads[0::2], treads[1::2], strict=True):
                pygame.draw.line(surface, TREAD, a, b, 1)
        pygame.draw.polygon(surface, PLATE, plate)
        pygame.draw.polygon(surface, PLATE_MARK, mark)
        return bounds

    def _draw_ghost(self, surface: pygame.Surface, pose: Pose) -> pygame.Rect:
        """The ghost: the chassis and tracks in a pale tint of the floor, outlined."""
        shape, view = self.shape, self.view
        px = view.points(to_world(shape.points, pose)).tolist()
        chassis, left, right, _, mark = (px[s] for s in shape.slices)
        fill, edge = blend(FLOOR, GHOST, 0.35), blend(FLOOR, GHOST, 0.8)
        bounds = pygame.draw.polygon(surface, fill, chassis)
        for track in (left, right):
            bounds.union_ip(pygame.draw.polygon(surface, edge, track, 1))
        pygame.draw.polygon(surface, edge, chassis, 1)
        pygame.draw.polygon(surface, edge, mark)
        return bounds
