"""The floor's texture in world coordinates and its view through the camera.

The texture (tiles, mottling at three scales, tile seams, stones under tape) lives in
arena metres at ``TEXEL_M`` per texel; :func:`floor_texture` paints it and
:func:`floor_view` samples it through the per-pixel rays of the distorted camera
(``cv2.remap``). Anything painted on the floor (tape, patches) belongs in
:func:`floor_texture`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.camera import Camera, FloatArray
from sandbox.sensing.vision.shapes import SHIFT
from sandbox.world.level import Arena, Bump

TILE_M = 0.40
"""Size of the floor tiles whose seams give the floor structure [m]. Assumption."""
TEXEL_M = 0.004
"""Resolution of the world-space floor texture [m]."""
ARENA_FLOOR_BGR = (168.0, 178.0, 186.0)
LAB_FLOOR_BGR = (92.0, 96.0, 100.0)
TAPE_BGR = (150.0, 192.0, 206.0)
PATCH_GAIN = 215.0
"""A terrain patch's tint [0-1] times this is its floor colour [0-255]."""

Colour = tuple[float, float, float]
Patch = tuple[FloatArray, Colour]
"""A terrain patch to paint: its polygon (n, 2) [m] and BGR colour [0-255]."""


def smooth_field(
    shape: tuple[int, int], cells: tuple[int, int], rng: np.random.Generator
) -> NDArray[np.float32]:
    """A smooth random field of unit standard deviation: coarse noise resized (cubic)."""
    coarse = rng.standard_normal((max(cells[1], 2), max(cells[0], 2))).astype(np.float32)
    field = cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)
    std = float(field.std())
    result = np.asarray(field / std if std > 0 else field, dtype=np.float32)
    return result


class FloorTexture:
    """A world-space floor texture: texel (i, j) is world (x0 + i t, y0 + j t)."""

    def __init__(self, x0: float, y0: float, x1: float, y1: float) -> None:
        self.x0, self.y0 = x0, y0
        self.cols = math.ceil((x1 - x0) / TEXEL_M) + 1
        self.rows = math.ceil((y1 - y0) / TEXEL_M) + 1
        self.image = np.zeros((self.rows, self.cols, 3), np.float32)

    def to_texel(self, xy: FloatArray) -> FloatArray:
        """World (x, y) [m] to texel coordinates."""
        result: FloatArray = (xy - (self.x0, self.y0)) / TEXEL_M
        return result

    def fixed(self, xy: FloatArray) -> NDArray[np.int32]:
        """World (x, y) [m] to texel coordinates in ``cv2.fillPoly``'s fixed point."""
        return np.rint(self.to_texel(xy) * (1 << SHIFT)).astype(np.int32)


def patch_bgr(tint: tuple[float, float, float]) -> Colour:
    """A terrain tint (red, green, blue) [0-1] as a floor colour, BGR [0-255].

    Dimmed to the arena floor's brightness; the tints' low chroma keeps every patch far
    from the plate's saturation, so the detector's threshold never picks one up.
    """
    r, g, b = tint
    return (PATCH_GAIN * b, PATCH_GAIN * g, PATCH_GAIN * r)


def floor_texture(
    arena: Arena,
    bumps: Sequence[Bump],
    lo: FloatArray,
    hi: FloatArray,
    strength: float,
    rng: np.random.Generator,
    patches: Sequence[Patch] = (),
) -> FloorTexture:
    """Paint the floor over the world rectangle ``lo``-``hi`` [m]: arena, mottling, seams, tape.

    Args:
        arena: the arena (its floor is lighter than the lab's around it).
        bumps: stones under tape.
        patches: terrain patches, painted over the arena floor in order, under its
            mottling and seams.
        lo: (x, y) lower corner of the area to paint [m].
        hi: (x, y) upper corner [m].
        strength: contrast of the texture and seams [0-1].
        rng: the random stream (mottling, tape angles).

    Returns:
        The texture, float BGR, slightly blurred (the printed floor's own sharpness).
    """
    tex = FloorTexture(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    shape = (tex.rows, tex.cols)
    w, h = arena.width_m, arena.height_m

    tex.image[:] = LAB_FLOOR_BGR
    arena_poly = tex.fixed(np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]))
    cv2.fillPoly(tex.image, [arena_poly], ARENA_FLOOR_BGR, cv2.LINE_AA, SHIFT)
    for polygon, colour in patches:
        cv2.fillPoly(tex.image, [tex.fixed(polygon)], colour, cv2.LINE_AA, SHIFT)

    # Mottling at three scales (2 cm, 10 cm, 50 cm), then tile seams.
    mottle = np.zeros(shape, np.float32)
    extent = (hi - lo).astype(float)
    for scale, weight in ((0.02, 0.35), (0.10, 0.35), (0.50, 0.30)):
        cells = (int(extent[0] / scale) + 2, int(extent[1] / scale) + 2)
        mottle += weight * smooth_field(shape, cells, rng)
    tex.image *= (1.0 + 0.10 * strength * mottle)[..., None]
    seam = np.ones(shape, np.float32)
    for x in np.arange(TILE_M, w, TILE_M):
        a, b = tex.fixed(np.array([[x, 0.0], [x, h]]))
        cv2.line(seam, tuple(a), tuple(b), 1.0 - 0.25 * strength, 2, cv2.LINE_AA, SHIFT)
    for y in np.arange(TILE_M, h, TILE_M):
        a, b = tex.fixed(np.array([[0.0, y], [w, y]]))
        cv2.line(seam, tuple(a), tuple(b), 1.0 - 0.25 * strength, 2, cv2.LINE_AA, SHIFT)
    tex.image *= seam[..., None]

    # Stones under tape: a rotated strip of tape over a slightly darker hump.
    for bump in bumps:
        angle = float(rng.uniform(0.0, math.pi))
        c, s = math.cos(angle), math.sin(angle)
        half_l, half_w = 1.8 * bump.radius_m, 1.2 * bump.radius_m
        corners = np.array(
            [[-half_l, -half_w], [half_l, -half_w], [half_l, half_w], [-half_l, half_w]]
        )
        world = corners @ np.array([[c, s], [-s, c]]) + (bump.x_m, bump.y_m)
        cv2.fillPoly(tex.image, [tex.fixed(world)], TAPE_BGR, cv2.LINE_AA, SHIFT)
        ring = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
        hump = np.column_stack([np.cos(ring), np.sin(ring)]) * bump.radius_m + (bump.x_m, bump.y_m)
        darker = (0.88 * TAPE_BGR[0], 0.88 * TAPE_BGR[1], 0.88 * TAPE_BGR[2])
        cv2.fillPoly(tex.image, [tex.fixed(hump)], darker, cv2.LINE_AA, SHIFT)

    tex.image = np.asarray(cv2.GaussianBlur(tex.image, (0, 0), 0.7), dtype=np.float32)
    return tex


def floor_view(
    camera: Camera,
    arena: Arena,
    bumps: Sequence[Bump],
    rng: np.random.Generator,
    patches: Sequence[Patch] = (),
) -> NDArray[np.float32]:
    """The floor seen through the camera, float BGR (H, W, 3), before lighting."""
    floor_xy = camera.floor_points(0.0)
    finite = np.isfinite(floor_xy).all(axis=-1)
    lo = floor_xy[finite].min(axis=0) - 0.1
    hi = floor_xy[finite].max(axis=0) + 0.1
    tex = floor_texture(arena, bumps, lo, hi, camera.spec.floor_texture, rng, patches)
    texel = tex.to_texel(floor_xy).astype(np.float32)
    floor = cv2.remap(
        tex.image, texel[..., 0], texel[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )
    return np.asarray(floor, dtype=np.float32)
