"""Things between the camera and the robot: dark patches, cables, a hand, tape on the plate.

A level places them in ``[[sensor.camera.occluders]]``; each is drawn over the image
(after the robot, before the sensor's noise and compression) while ``t_start_s <= t <
t_end_s``, at the height given (so the camera's perspective applies):

- ``patch``: a dark rectangle fixed in the arena, ``centre_m`` and ``size_m``;
- ``cable``: a dark line ``width_m`` wide from ``centre_m`` to ``end_m``;
- ``hand``: a skin-coloured blob of radius ``size_m[0]`` over the robot (it follows the
  robot: the robot is hidden, a dropout);
- ``plate_cover``: tape over the front ``fraction`` of the plate's length, moving with
  the robot (the detector then sees a shortened, symmetric-looking plate).
"""

from __future__ import annotations

import math
from typing import Literal, Protocol

import cv2
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from sandbox.world.types import Pose

FloatArray = NDArray[np.float64]

DARK_BGR = (38.0, 38.0, 40.0)
SKIN_BGR = (120.0, 150.0, 196.0)
TAPE_COVER_BGR = (60.0, 62.0, 64.0)


class OccluderSpec(BaseModel):
    """One occluder over the image for a time window."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["patch", "cable", "hand", "plate_cover"] = Field(
        description='"patch", "cable", "hand" (follows the robot) or "plate_cover" (on the plate).'
    )
    centre_m: tuple[float, float] = Field(
        (1.2, 1.35), description="Patch centre, or the cable's first end, world (x, y) [m]."
    )
    end_m: tuple[float, float] = Field((1.2, 2.0), description="The cable's other end [m].")
    size_m: tuple[float, float] = Field(
        (0.2, 0.2), description="Patch size (x, y) [m]; for a hand, its radius first [m]."
    )
    width_m: float = Field(0.012, gt=0, description="The cable's width [m].")
    height_m: float = Field(0.3, ge=0, description="Height above the floor [m].")
    fraction: float = Field(
        0.35, gt=0, lt=1, description="Plate cover: the front fraction of the plate covered [-]."
    )
    t_start_s: float = Field(0.0, ge=0, description="Shown from this time [s].")
    t_end_s: float = Field(1e9, gt=0, description="Shown until this time [s].")

    def active(self, t: float) -> bool:
        """Whether the occluder is drawn at time ``t`` [s]."""
        return self.t_start_s <= t < self.t_end_s


def occluder_polygon(
    spec: OccluderSpec, robot: Pose | None, plate: FloatArray, plate_height_m: float
) -> tuple[FloatArray, tuple[float, float, float]] | None:
    """The occluder's outline in world coordinates (N, 3) [m] and its colour.

    Args:
        spec: the occluder.
        robot: the robot's pose (for ``hand`` and ``plate_cover``); None: not in view.
        plate: the plate outline in the body frame (M, 2) [m].
        plate_height_m: the plate's height [m].

    Returns:
        (outline, BGR colour), or None when there is nothing to draw.
    """
    if spec.kind == "patch":
        (cx, cy), (sx, sy) = spec.centre_m, spec.size_m
        pts = [(cx - sx / 2, cy - sy / 2), (cx + sx / 2, cy - sy / 2)]
        pts += [(cx + sx / 2, cy + sy / 2), (cx - sx / 2, cy + sy / 2)]
        return _lift(np.array(pts), spec.height_m), DARK_BGR
    if spec.kind == "cable":
        a, b = np.array(spec.centre_m), np.array(spec.end_m)
        d = b - a
        n = np.array([-d[1], d[0]]) / max(float(np.hypot(*d)), 1e-9) * spec.width_m / 2
        return _lift(np.array([a + n, b + n, b - n, a - n]), spec.height_m), DARK_BGR
    if robot is None:
        return None
    if spec.kind == "hand":
        ang = np.linspace(0.0, 2.0 * math.pi, 28, endpoint=False)
        radius = spec.size_m[0] * (1.0 + 0.15 * np.cos(3 * ang))
        ring = np.column_stack([radius * np.cos(ang), radius * np.sin(ang)])
        height = max(spec.height_m, plate_height_m + 0.01)
        lifted = _lift(ring + np.array([robot.x, robot.y]), height)
        return lifted, SKIN_BGR
    # plate_cover: the plate's front part, x >= x_cut, as a box slightly larger than it.
    x_max, x_min = float(plate[:, 0].max()), float(plate[:, 0].min())
    x_cut = x_max - spec.fraction * (x_max - x_min)
    half_w = 1.1 * float(np.abs(plate[:, 1]).max())
    body = np.array(
        [[x_cut, -half_w], [x_max + 0.005, -half_w], [x_max + 0.005, half_w], [x_cut, half_w]]
    )
    c, s = math.cos(robot.theta), math.sin(robot.theta)
    world = body @ np.array([[c, s], [-s, c]]) + (robot.x, robot.y)
    return _lift(world, plate_height_m + 0.001), TAPE_COVER_BGR


def _lift(xy: FloatArray, z: float) -> FloatArray:
    return np.column_stack([xy, np.full(len(xy), z)])


def fill_polygon(
    image: NDArray[np.uint8],
    uv: FloatArray,
    colour: tuple[float, float, float],
    origin: tuple[int, int],
) -> None:
    """Fill a projected outline (N, 2) [px] into ``image`` whose corner is ``origin``."""
    shift = 4
    q = np.rint((uv - origin) * (1 << shift)).astype(np.int32)
    cv2.fillPoly(image, [q], colour, cv2.LINE_AA, shift)


class Projector(Protocol):
    """What drawing occluders needs of a camera model (``camera.CameraModel`` has it)."""

    def project(self, points: FloatArray) -> FloatArray:
        """World points (N, 3) [m] to pixels (N, 2)."""
        ...

    def visible(self, points: FloatArray) -> NDArray[np.bool_]:
        """Which world points (N, 3) are in front of the camera, where the model holds."""
        ...


def project_occluders(
    specs: tuple[OccluderSpec, ...],
    model: Projector,
    robot: Pose | None,
    plate: FloatArray,
    plate_height_m: float,
    t: float,
) -> list[tuple[FloatArray, tuple[float, float, float]]]:
    """The occluders active at ``t`` [s], projected through ``model``: (pixels (N, 2), BGR)."""
    out = []
    for spec in specs:
        if not spec.active(t):
            continue
        found = occluder_polygon(spec, robot, plate, plate_height_m)
        if found is None:
            continue
        world, colour = found
        world = _densify(world, 0.02)
        if not model.visible(world).all():
            continue
        out.append((model.project(world), colour))
    return out


def _densify(poly: FloatArray, step: float) -> FloatArray:
    """Points along a closed polygon's edges, none longer than ``step`` [m] (lens bends them)."""
    out: list[FloatArray] = []
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        k = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        out.append(a + (np.arange(k)[:, None] / k) * (b - a))
    return np.concatenate(out)
