"""Drawing the arena and the robot with pygame, in metres scaled to pixels, y up.

:class:`Viewport` maps world metres (x right, y up, origin in the arena's lower-left
corner) into a pixel rectangle (y down) with one scale [px/m] that fits the arena, and is
rebuilt when the window is resized. :class:`SceneRenderer` caches everything that does
not move (floor, grid, walls, bumps, the reference path) on one surface, built once per
window size; each frame it restores from that surface only the areas drawn over in the
previous frame, then draws what moves: rocks at their current poses, the fading trail,
the reference point, the pose estimate and the robot (tracks with moving treads, the
chassis, the plate on top).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pygame
from numpy.typing import NDArray

from sandbox.outputs.plots import robot_outline
from sandbox.world.level import Bump, Level, Rock
from sandbox.world.robot import RobotSpec
from sandbox.world.terrain import patch_tint
from sandbox.world.types import Pose

Colour = tuple[int, int, int]
FloatArray = NDArray[np.float64]

BACKGROUND: Colour = (30, 32, 36)
FLOOR: Colour = (236, 233, 224)
GRID_MINOR: Colour = (224, 220, 209)
GRID_MAJOR: Colour = (205, 200, 186)
WALL: Colour = (70, 70, 76)
BUMP_FILL: Colour = (232, 217, 168)
BUMP_EDGE: Colour = (156, 138, 74)
ROCK_FILL: Colour = (140, 140, 140)
ROCK_EDGE: Colour = (64, 64, 64)
REFERENCE: Colour = (40, 110, 200)
REFERENCE_POINT: Colour = (20, 70, 170)
TRAIL: Colour = (205, 45, 35)
ERROR_LINE: Colour = (150, 60, 150)
TRACK: Colour = (45, 45, 48)
TREAD: Colour = (110, 110, 116)
CHASSIS: Colour = (190, 55, 45)
PLATE: Colour = (246, 246, 240)
PLATE_MARK: Colour = (30, 30, 30)
ESTIMATE: Colour = (240, 150, 20)
START: Colour = (60, 160, 80)

GRID_STEP_M = 0.1
"""Minor grid spacing [m]; every fifth line is a major one (0.5 m)."""

MARGIN_M = 0.06
"""Space kept around the arena [m]."""

TRAIL_SEGMENTS = 8
"""The trail fades in this many steps, oldest (palest) first."""

TREADS_PER_TRACK = 6
"""Tread marks drawn across each track."""


def blend(a: Colour, b: Colour, f: float) -> Colour:
    """The colour a fraction ``f`` of the way from ``a`` to ``b``.

    >>> blend((0, 0, 0), (200, 100, 50), 0.5)
    (100, 50, 25)
    """
    return (
        round(a[0] + (b[0] - a[0]) * f),
        round(a[1] + (b[1] - a[1]) * f),
        round(a[2] + (b[2] - a[2]) * f),
    )


class Viewport:
    """World metres (y up) to pixels (y down) in a rectangle, at one scale that fits.

    Args:
        rect: the pixel rectangle (x, y, width, height) to draw the arena in.
        width_m: arena width [m].
        height_m: arena height [m].
        margin_m: space kept around the arena [m].

    >>> v = Viewport((0, 0, 300, 250), 2.0, 2.0, margin_m=0.25)
    >>> v.scale  # [px/m]
    100.0
    >>> v.point(0.0, 0.0), v.point(2.0, 2.0)  # y up: the top-right corner is row 25
    ((50.0, 225.0), (250.0, 25.0))
    """

    def __init__(
        self, rect: tuple[int, int, int, int], width_m: float, height_m: float,
        margin_m: float = MARGIN_M,
    ) -> None:
        x, y, w, h = rect
        self.rect = rect
        self.scale = max(
            min(w / (width_m + 2.0 * margin_m), h / (height_m + 2.0 * margin_m)), 1e-6
        )  # [px/m]
        self.x0 = x + 0.5 * (w - width_m * self.scale)  # pixel column of x = 0
        self.y0 = y + 0.5 * (h + height_m * self.scale)  # pixel row of y = 0

    def point(self, x: float, y: float) -> tuple[float, float]:
        """The pixel of world point (x, y) [m]."""
        return (self.x0 + x * self.scale, self.y0 - y * self.scale)

    def points(self, xy: FloatArray) -> FloatArray:
        """Pixels of an (n, 2) array of world points [m]."""
        out = np.empty_like(xy)
        out[:, 0] = self.x0 + xy[:, 0] * self.scale
        out[:, 1] = self.y0 - xy[:, 1] * self.scale
        return out

    def length(self, metres: float) -> float:
        """A length in pixels."""
        return metres * self.scale


class Trail:
    """The robot's recent positions [m], a fixed-size ring buffer.

    >>> t = Trail(3)
    >>> for i in range(5):
    ...     t.append(float(i), 0.0)
    >>> t.points()[:, 0].tolist()
    [2.0, 3.0, 4.0]
    """

    def __init__(self, capacity: int = 600) -> None:
        self._xy = np.zeros((capacity, 2))
        self._count = 0
        self._head = 0

    def clear(self) -> None:
        """Forget every point."""
        self._count = 0
        self._head = 0

    def append(self, x: float, y: float) -> None:
        """Add the newest point."""
        self._xy[self._head] = (x, y)
        self._head = (self._head + 1) % len(self._xy)
        self._count = min(self._count + 1, len(self._xy))

    def __len__(self) -> int:
        return self._count

    def points(self) -> FloatArray:
        """The points, oldest first, as an (n, 2) array [m]."""
        if self._count < len(self._xy):
            return self._xy[: self._count]
        return np.roll(self._xy, -self._head, axis=0)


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
    """

    pose: Pose
    reference: Pose
    estimate: Pose | None
    rocks: list[Pose]
    trail: FloatArray
    tread_phase_m: tuple[float, float] = (0.0, 0.0)


class RobotShape:
    """The robot's outline in its body frame (x forward, y left) [m], built once."""

    def __init__(self, spec: RobotSpec) -> None:
        length, width, gauge = spec.length_m, spec.width_m, spec.track_gauge_m
        track_w = min(max(width - gauge, 0.2 * width), 0.45 * width)  # visible at any scale
        self.track_length = 0.96 * length
        self.track_half_width = 0.5 * track_w
        self.gauge = gauge
        half_l = 0.5 * self.track_length
        parts: list[list[tuple[float, float]]] = [
            robot_outline(Pose(0.0, 0.0, 0.0), length, width),  # chassis, nose first
        ]
        for side in (1.0, -1.0):  # left, right track
            yc = side * 0.5 * gauge
            y0, y1 = yc - self.track_half_width, yc + self.track_half_width
            parts.append([(half_l, y0), (half_l, y1), (-half_l, y1), (-half_l, y0)])
        plate_l, plate_w = 0.62 * length, max(gauge - track_w, 0.3 * width)
        px0, px1 = -0.5 * plate_l, 0.5 * plate_l
        py = 0.5 * plate_w
        parts.append([(px1, -py), (px1, py), (px0, py), (px0, -py)])  # plate
        parts.append([(px1 - 0.05 * length, 0.0), (px1 - 0.22 * length, 0.35 * plate_w),
                      (px1 - 0.22 * length, -0.35 * plate_w)])  # heading mark on the plate
        self.slices: list[slice] = []
        start = 0
        for part in parts:
            self.slices.append(slice(start, start + len(part)))
            start += len(part)
        self.points = np.array([p for part in parts for p in part], dtype=np.float64)
        self._tread_index = np.arange(TREADS_PER_TRACK, dtype=np.float64)

    def treads(self, phase_m: tuple[float, float]) -> FloatArray:
        """Tread mark end points in the body frame, (2 * 2 * TREADS_PER_TRACK, 2) [m]."""
        length = self.track_length
        pitch = length / TREADS_PER_TRACK
        rows = []
        for side, phase in ((1.0, phase_m[0]), (-1.0, phase_m[1])):
            x = (self._tread_index * pitch + phase % pitch) % length - 0.5 * length
            yc = side * 0.5 * self.gauge
            inner = np.column_stack((x, np.full_like(x, yc - 0.8 * self.track_half_width)))
            outer = np.column_stack((x, np.full_like(x, yc + 0.8 * self.track_half_width)))
            rows.append(np.stack((inner, outer), axis=1).reshape(-1, 2))
        return np.concatenate(rows)


def to_world(body: FloatArray, pose: Pose) -> FloatArray:
    """Body-frame points [m] placed at ``pose``, in the world frame [m]."""
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    out = np.empty_like(body)
    out[:, 0] = pose.x + c * body[:, 0] - s * body[:, 1]
    out[:, 1] = pose.y + s * body[:, 0] + c * body[:, 1]
    return out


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
        local = Viewport((0, 0, self.rect.width, self.rect.height), arena.width_m,
                         arena.height_m)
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
        floor = pygame.Rect(round(x0), round(y1), round(view.length(arena.width_m)),
                            round(view.length(arena.height_m)))
        surface.fill(FLOOR, floor)
        for patch in self.level.terrain:  # tinted by friction, under the grid
            tint = tuple(round(255 * c) for c in patch_tint(patch, self.level.robot))
            corners = view.points(np.asarray(patch.points_m, dtype=np.float64)).tolist()
            pygame.draw.polygon(surface, tint, corners)
        for axis_len, other_len, vertical in ((arena.width_m, arena.height_m, True),
                                              (arena.height_m, arena.width_m, False)):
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
                tip = view.point(pose.x + rock.radius_m * math.cos(pose.theta),
                                 pose.y + rock.radius_m * math.sin(pose.theta))
                pygame.draw.line(surface, ROCK_EDGE, centre, tip, 2)
        drawn.extend(self._draw_trail(surface, frame.trail))
        ref = frame.reference
        ref_px = view.point(ref.x, ref.y)
        robot_px = view.point(frame.pose.x, frame.pose.y)
        drawn.append(pygame.draw.line(surface, ERROR_LINE, robot_px, ref_px, 1))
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

    def _draw_robot(self, surface: pygame.Surface, pose: Pose, phase: tuple[float, float]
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


class CameraView:
    """The vision sensor's camera frame, drawn in the side panel.

    A sensor with a camera has ``last_frame`` (an (h, w, 3) BGR or (h, w) grey uint8
    array, or None before the first frame). When it also counts ``frames_captured``, the
    frame is fetched, converted and scaled only when that count changes; otherwise on
    every draw.
    """

    def __init__(self) -> None:
        self._key: object = object()
        self._surface: pygame.Surface | None = None
        self._scaled: pygame.Surface | None = None

    @staticmethod
    def to_surface(image: object) -> pygame.Surface | None:
        """A BGR or grey uint8 image array as a surface (None when it is neither)."""
        array = np.asarray(image)
        if array.ndim == 2:
            array = np.repeat(array[:, :, None], 3, axis=2)
        if array.ndim != 3 or array.shape[2] < 3:
            return None
        rgb = np.ascontiguousarray(array[:, :, 2::-1].swapaxes(0, 1)).astype(np.uint8)
        return pygame.surfarray.make_surface(rgb)

    def draw(self, surface: pygame.Surface, rect: pygame.Rect, sensor: object,
             *, force: bool = False) -> pygame.Rect | None:
        """Draw the sensor's frame scaled into ``rect`` (keeping its aspect) when it is new.

        Returns:
            The area drawn, or None when nothing was (no frame yet, or the frame and the
            area are unchanged and not ``force``).
        """
        key = getattr(sensor, "frames_captured", None)
        fresh = key is None or key != self._key
        if fresh:
            image = getattr(sensor, "last_frame", None)
            frame = None if image is None else self.to_surface(image)
            if frame is None:
                return None
            self._surface, self._scaled, self._key = frame, None, key
        elif self._surface is None or not (force or self._scaled is None):
            return None
        assert self._surface is not None
        w, h = self._surface.get_size()
        scale = min(rect.width / w, rect.height / h)
        size = (max(1, int(w * scale)), max(1, int(h * scale)))
        if self._scaled is None or self._scaled.get_size() != size:
            self._scaled = pygame.transform.smoothscale(self._surface, size)
        surface.blit(self._scaled, rect.topleft)
        return pygame.draw.rect(surface, PLATE_MARK, (*rect.topleft, *size), 1)
