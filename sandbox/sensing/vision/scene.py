"""The static scene around the robot: walls, lighting and the sensor-noise bank.

Walls are projected with the true camera model and filled (painter's order); the
lighting is a per-pixel gain (vignetting, a lamp gradient, soft blobs); the noise bank
holds precomputed Gaussian noise cut at random offsets.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.camera import Camera, FloatArray
from sandbox.sensing.vision.floor import smooth_field
from sandbox.sensing.vision.shapes import SHIFT, Colour, Image, densify
from sandbox.world.level import Arena

WALL_HEIGHT_M = 0.10
"""Height of the arena walls [m]. Assumption (the paper does not give it)."""
WALL_THICKNESS_M = 0.03
"""Thickness of the arena walls [m]. Assumption."""
WALL_TOP_BGR = (205.0, 208.0, 212.0)
WALL_FACE_BGR = (150.0, 154.0, 160.0)
ROCK_BGR = (105.0, 112.0, 118.0)
CHECKER_DARK = 25.0
CHECKER_LIGHT = 225.0


def fill_world_polygon(
    image: NDArray[np.float32] | Image,
    camera: Camera,
    points: FloatArray,
    colour: Colour,
) -> None:
    """Project a closed world polygon (N, 3) and fill it; skipped if any point is not visible."""
    if not camera.model.visible(points).all():
        return
    uv = camera.model.project(points)
    cv2.fillPoly(image, [np.rint(uv * (1 << SHIFT)).astype(np.int32)], colour, cv2.LINE_AA, SHIFT)


def draw_walls(image: NDArray[np.float32], camera: Camera, arena: Arena) -> None:
    """The four walls: inner faces first, then their tops (painter's order)."""
    w, h, t, z = arena.width_m, arena.height_m, WALL_THICKNESS_M, WALL_HEIGHT_M
    boxes = [(-t, w + t, -t, 0.0), (-t, w + t, h, h + t), (-t, 0.0, 0.0, h), (w, w + t, 0.0, h)]
    inner = [
        ((-t, 0.0), (w + t, 0.0)),
        ((-t, h), (w + t, h)),
        ((0.0, 0.0), (0.0, h)),
        ((w, 0.0), (w, h)),
    ]
    for (ax, ay), (bx, by) in inner:
        face = np.array([[ax, ay, 0.0], [bx, by, 0.0], [bx, by, z], [ax, ay, z]])
        fill_world_polygon(image, camera, densify(face, 0.02), WALL_FACE_BGR)
    for x0, x1, y0, y1 in boxes:
        top = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
        fill_world_polygon(image, camera, densify(top, 0.02), WALL_TOP_BGR)


def lighting(camera: Camera, strength: float, rng: np.random.Generator) -> NDArray[np.float32]:
    """Gain per pixel (H, W): vignetting, a lamp gradient and soft blobs, mean about 1."""
    hgt, wid = camera.height, camera.width
    u = np.linspace(-1.0, 1.0, wid, dtype=np.float32)[None, :]
    v = np.linspace(-1.0, 1.0, hgt, dtype=np.float32)[:, None] * (hgt / wid)
    r2 = (u * u + v * v) / (1.0 + (hgt / wid) ** 2)
    angle = float(rng.uniform(0.0, 2.0 * math.pi))
    gradient = math.cos(angle) * u + math.sin(angle) * v
    blobs = smooth_field((hgt, wid), (5, 4), rng)
    gain = 1.05 - 0.35 * strength * r2 + 0.12 * strength * gradient + 0.06 * strength * blobs
    result: NDArray[np.float32] = np.clip(gain, 0.3, 1.5).astype(np.float32)
    return result


class NoiseBank:
    """Precomputed Gaussian noise, cut at random offsets.

    The noise is stored as its positive and negative parts (two uint8 arrays), so that
    adding it to an 8-bit image is two saturating OpenCV operations, exactly
    clip(image + round(n), 0, 255).

    Args:
        shape: (rows, cols, channels) of the bank; at least the largest region noised.
        sigma: standard deviation [grey levels].
        rng: the random stream (the bank and every offset come from it).
    """

    def __init__(self, shape: tuple[int, int, int], sigma: float, rng: np.random.Generator) -> None:
        self.sigma = sigma
        self.rng = rng
        noise = np.rint(rng.normal(0.0, sigma, shape)) if sigma > 0 else np.zeros(shape)
        self.pos = np.clip(noise, 0, 255).astype(np.uint8)
        self.neg = np.clip(-noise, 0, 255).astype(np.uint8)

    def apply(self, region: Image) -> None:
        """Add fresh noise to ``region`` in place."""
        if self.sigma <= 0:
            return
        rows, cols = region.shape[:2]
        oy, ox = self.rng.integers(0, (self.pos.shape[0] - rows + 1, self.pos.shape[1] - cols + 1))
        cv2.add(region, self.pos[oy : oy + rows, ox : ox + cols], dst=region)
        cv2.subtract(region, self.neg[oy : oy + rows, ox : ox + cols], dst=region)
