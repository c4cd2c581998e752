"""The shapes the camera sees, in their own frames: the robot's outline and rocket plate, rocks.

Also the drawing conventions shared by the renderer's modules: 8-bit BGR images, BGR
colours and pixel boxes, and the sub-pixel precision given to ``cv2.fillPoly``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.camera import FloatArray
from sandbox.world.level import Rock
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Pose

Image = NDArray[np.uint8]
Colour = tuple[float, float, float]
"""A BGR colour [0-255]."""
Box = tuple[int, int, int, int]
"""A pixel rectangle (x0, y0, x1, y1), end-exclusive."""

SHIFT = 4
"""Fractional bits of the vertices given to ``cv2.fillPoly`` (1/16 px)."""
SUPERSAMPLE = 8
"""The plate is drawn at this many samples per pixel along each axis (coverage)."""

TRACK_BGR = (29.0, 28.0, 29.0)
CHASSIS_SIDE_BGR = (32.0, 42.0, 32.0)
CHASSIS_TOP_BGR = (50.0, 92.0, 50.0)


def rocket_plate(robot: RobotSpec) -> FloatArray:
    """The rocket-shaped plate's outline in the body frame, (N, 2) [m].

    An ogive nose pointing along body +x, a tube and two swept fins at the back, sized to
    the robot (length 0.76 L, fin span 0.72 W) and shifted so that its area centroid is the
    body origin: the detected centroid is then the robot's position. The nose tip is the
    contour point farthest from the centroid (the fin tips are about 25 % closer).
    """
    lp = 0.76 * robot.length_m
    tube = 0.2 * robot.width_m
    fin = 0.36 * robot.width_m
    # The nose runs from the tip (x = lp / 2) to mid-length, y = tube sin(pi s / 2).
    upper = [
        ((0.5 - 0.5 * s) * lp, tube * math.sin(0.5 * math.pi * s)) for s in np.linspace(0, 1, 7)
    ]
    upper += [
        (-0.30 * lp, tube),
        (-0.47 * lp, fin),
        (-0.50 * lp, 0.75 * tube),
        (-0.46 * lp, 0.45 * tube),
    ]
    up = np.array(upper)
    low = up[::-1].copy()
    low[:, 1] *= -1.0
    poly = np.concatenate([up, low[:-1]])
    _, cx, cy = polygon_centroid(poly)
    poly -= (cx, cy)
    return densify(poly, 0.02 * robot.length_m / 0.18)


def polygon_centroid(poly: FloatArray) -> tuple[float, float, float]:
    """Area and centroid (area [m^2], x [m], y [m]) of a simple polygon (N, 2)."""
    x, y = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = float(cross.sum() / 2.0)
    return (
        area,
        float(((x + x1) * cross).sum() / (6 * area)),
        float(((y + y1) * cross).sum() / (6 * area)),
    )


def densify(poly: FloatArray, step: float) -> FloatArray:
    """Insert points along a closed polygon's edges (N, 2 or 3) so none exceeds ``step`` [m].

    Straight world edges bend under lens distortion; drawing them densified keeps the
    drawn shape on the distortion model.
    """
    out: list[FloatArray] = []
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        k = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        t = np.arange(k)[:, None] / k
        out.append(a + t * (b - a))
    return np.concatenate(out)


def _box_corners(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> FloatArray:
    return np.array(
        [[x, y, z] for z in (z0, z1) for (x, y) in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
    )


class RobotShape:
    """The robot as seen from above: tracks, chassis and plate, in the body frame [m].

    Attributes:
        points: all outline points, (N, 3) [m] (x forward, y left, z up).
        plate: the plate outline (M, 2) [m].
        plate_height_m: height of the plate [m].
    """

    def __init__(self, robot: RobotSpec, plate_height_m: float) -> None:
        h = max(plate_height_m, 0.01)  # the body's heights scale with the plate's
        length, width = robot.length_m, robot.width_m
        track_w = max(width - robot.track_gauge_m, 0.12 * width)
        track_y = 0.5 * width - 0.5 * track_w
        chassis_y = 0.5 * width - track_w
        track_l = 0.5 * 0.96 * length
        chassis_l = 0.5 * 0.94 * length
        self.plate = rocket_plate(robot)
        self.plate_height_m = plate_height_m
        parts = [
            _box_corners(
                -track_l, track_l, track_y - 0.5 * track_w, track_y + 0.5 * track_w, 0, 0.6 * h
            ),
            _box_corners(
                -track_l, track_l, -track_y - 0.5 * track_w, -track_y + 0.5 * track_w, 0, 0.6 * h
            ),
            _box_corners(-chassis_l, chassis_l, -chassis_y, chassis_y, 0.25 * h, 0.85 * h),
            np.column_stack([self.plate, np.full(len(self.plate), plate_height_m)]),
        ]
        self.points: FloatArray = np.ascontiguousarray(np.concatenate(parts))
        self.track_left = slice(0, 8)
        self.track_right = slice(8, 16)
        self.chassis = slice(16, 24)
        self.chassis_top = slice(20, 24)
        self.plate_slice = slice(24, 24 + len(self.plate))
        self.radius_m = float(np.max(np.hypot(self.points[:, 0], self.points[:, 1])))


class RockShape:
    """A rock's outline in its own frame: a base (z = 0) and a top, (N, 3) [m]."""

    def __init__(self, rock: Rock, rng: np.random.Generator) -> None:
        n = 14
        ang = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        radius = rock.radius_m * (1.0 + 0.12 * rng.standard_normal(n)).clip(0.75, 1.2)
        radius *= rock.radius_m / float(radius.max())
        ring = np.column_stack([radius * np.cos(ang), radius * np.sin(ang)])
        top_z = min(0.8 * rock.radius_m, 0.06)
        self.base = np.column_stack([ring, np.zeros(n)])
        self.top = np.column_stack([0.7 * ring, np.full(n, top_z)])
        self.tint = float(rng.uniform(0.8, 1.15))
        self.radius_m = rock.radius_m

    def world(self, pose: Pose) -> tuple[FloatArray, FloatArray]:
        """The base and top outlines placed at ``pose``, world (N, 3) [m]."""
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        off = np.array([pose.x, pose.y, 0.0])
        return self.base @ rot + off, self.top @ rot + off
