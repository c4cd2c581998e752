"""Filling the robot into a frame: its projected outline drawn over the background.

The tracks and the chassis are convex hulls of their projected box corners (8-connected
fills at 1/16 px); the plate is filled with its pixel coverage from 8 x 8 supersampling,
as a sensor integrating light over each pixel would, so that its partly covered rim
pixels carry its sub-pixel position. Also the pixel-box helpers the renderer uses to
redraw only what changed.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from sandbox.sensing.vision.camera import FloatArray
from sandbox.sensing.vision.shapes import SHIFT, SUPERSAMPLE, Box, Colour, Image, RobotShape


def _scaled(colour: Colour, gain: float) -> Colour:
    return (
        min(colour[0] * gain, 255.0),
        min(colour[1] * gain, 255.0),
        min(colour[2] * gain, 255.0),
    )


def overlap(a: Box, b: Box) -> bool:
    """Whether two pixel boxes overlap."""
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def merge(boxes: list[Box]) -> list[Box]:
    """Union overlapping boxes until none overlap."""
    out = list(boxes)
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                if overlap(a, b):
                    out[i] = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out


def draw_robot(
    image: Image,
    shape: RobotShape,
    colours: tuple[Colour, Colour, Colour, Colour],
    uv: FloatArray,
    origin: tuple[int, int],
    gain: float,
) -> None:
    """Fill the robot's projected outline ``uv`` into ``image`` whose corner is ``origin``.

    Tracks, chassis sides and top as convex hulls; the plate with its pixel coverage.
    ``colours`` are (tracks, chassis side, chassis top, plate), scaled by the lighting
    ``gain`` at the robot.
    """
    q = np.rint((uv[: shape.plate_slice.start] - origin) * (1 << SHIFT)).astype(np.int32)
    track, side, top, plate = (_scaled(c, gain) for c in colours)
    hull_l = cv2.convexHull(q[shape.track_left])
    hull_r = cv2.convexHull(q[shape.track_right])
    hull_c = cv2.convexHull(q[shape.chassis])
    cv2.fillPoly(image, [hull_l, hull_r], track, cv2.LINE_8, SHIFT)
    cv2.fillPoly(image, [hull_c], side, cv2.LINE_8, SHIFT)
    cv2.fillPoly(image, [q[shape.chassis_top]], top, cv2.LINE_8, SHIFT)
    draw_plate(image, uv[shape.plate_slice] - origin, plate)


def draw_plate(image: Image, uv: FloatArray, colour: tuple[float, float, float]) -> None:
    """Fill the plate with its pixel coverage (8 x 8 supersampling).

    As a sensor integrating light over each pixel would: the partly covered edge
    pixels carry the plate's sub-pixel position.
    """
    rows, cols = image.shape[:2]
    lo = uv.min(axis=0)
    hi = uv.max(axis=0)
    x0 = max(math.floor(lo[0]) - 1, 0)
    y0 = max(math.floor(lo[1]) - 1, 0)
    x1 = min(math.ceil(hi[0]) + 2, cols)
    y1 = min(math.ceil(hi[1]) + 2, rows)
    if x0 >= x1 or y0 >= y1:
        return
    s = SUPERSAMPLE
    fine = np.rint(((uv - (x0, y0)) * s + 0.5 * (s - 1)) * (1 << SHIFT)).astype(np.int32)
    mask = np.zeros(((y1 - y0) * s, (x1 - x0) * s), np.uint8)
    cv2.fillPoly(mask, [fine], 255, cv2.LINE_8, SHIFT)
    alpha = cv2.resize(mask, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA).astype(np.float32)
    alpha *= 1.0 / 255.0
    patch = image[y0:y1, x0:x1]
    paint = np.empty_like(patch)
    paint[:] = colour
    cv2.blendLinear(patch, paint, 1.0 - alpha, alpha, dst=patch)
