"""The camera's static background: floor, walls, rocks, lighting and optics blur, cached.

The floor texture, the walls and the lighting gain are made once (``floor``, ``scene``);
the rocks are drawn over them with the camera model, and a rock that moves has only the
boxes it left and entered recomposed. The frame renderer (``render``) restores the regions
it redraws from this image.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.camera import Camera, FloatArray
from sandbox.sensing.vision.effects import vignetting_gain
from sandbox.sensing.vision.floor import floor_view, patch_bgr
from sandbox.sensing.vision.robot_draw import merge
from sandbox.sensing.vision.scene import ROCK_BGR, draw_walls, lighting
from sandbox.sensing.vision.shapes import SHIFT, Box, Image, RockShape
from sandbox.world.level import Bump, Level, Rock
from sandbox.world.terrain import patch_tint
from sandbox.world.types import Pose


def clip_box(uv: FloatArray, margin: int, width: int, height: int) -> Box | None:
    """The pixel box (x0, y0, x1, y1) around ``uv`` plus ``margin``, clipped to the frame.

    None when nothing of it lies inside the ``width`` x ``height`` frame.
    """
    lo = uv.min(axis=0)
    hi = uv.max(axis=0)
    x0 = max(math.floor(lo[0]) - margin, 0)
    y0 = max(math.floor(lo[1]) - margin, 0)
    x1 = min(math.ceil(hi[0]) + margin + 1, width)
    y1 = min(math.ceil(hi[1]) + margin + 1, height)
    if x0 >= x1 or y0 >= y1:
        return None
    return (x0, y0, x1, y1)


class StaticBackground:
    """What the camera sees without the robot, and the lighting gain.

    Args:
        level: the level (arena, walls, stones, terrain patches).
        camera: the camera (true model; its spec sets lighting, vignetting, blur).
        rng: the random stream for the floor texture, the lighting and the rock shapes.
    """

    def __init__(self, level: Level, camera: Camera, rng: np.random.Generator) -> None:
        spec = camera.spec
        self.camera = camera
        self.width, self.height = camera.width, camera.height
        sigma = spec.optics_blur_sigma_px
        self.blur_sigma_px = sigma
        self.blur_radius = math.ceil(3 * sigma) if sigma > 0 else 0
        bumps = [s for s in level.stones if isinstance(s, Bump)]
        rocks = [s for s in level.stones if isinstance(s, Rock)]
        patches = [
            (np.asarray(p.points_m, dtype=np.float64), patch_bgr(patch_tint(p, level.robot)))
            for p in level.terrain
        ]
        scene = floor_view(camera, level.arena, bumps, rng, patches)
        if level.arena.walls:
            draw_walls(scene, camera, level.arena)
        self._scene = scene
        self.gain: NDArray[np.float32] = lighting(camera, spec.lighting_unevenness, rng)
        if spec.vignetting > 0:
            self.gain *= vignetting_gain(self.height, self.width, spec.vignetting)
        self._rock_shapes = [RockShape(r, rng) for r in rocks]
        self._rock_poses = [Pose(r.x_m, r.y_m, 0.0) for r in rocks]
        self.image: Image = np.zeros((self.height, self.width, 3), np.uint8)
        self.update((0, 0, self.width, self.height))

    def _rock_box(self, index: int, pose: Pose) -> Box | None:
        base, top = self._rock_shapes[index].world(pose)
        pts = np.concatenate([base, top])
        if not self.camera.model.visible(pts).all():
            return None
        uv = self.camera.model.project(pts)
        return clip_box(uv, 2 + self.blur_radius, self.width, self.height)

    def update(self, box: Box) -> None:
        """Recompose the background inside ``box``: scene, rocks, lighting, optics blur."""
        r = self.blur_radius
        x0, y0 = max(box[0] - r, 0), max(box[1] - r, 0)
        x1, y1 = min(box[2] + r, self.width), min(box[3] + r, self.height)
        patch = self._scene[y0:y1, x0:x1].copy()
        for shape, pose in zip(self._rock_shapes, self._rock_poses, strict=True):
            base, top = shape.world(pose)
            hull_pts = np.concatenate([base, top])
            if not self.camera.model.visible(hull_pts).all():
                continue
            uv = self.camera.model.project(hull_pts) - (x0, y0)
            hull = cv2.convexHull(np.rint(uv * (1 << SHIFT)).astype(np.int32))
            dark = tuple(0.65 * shape.tint * c for c in ROCK_BGR)
            cv2.fillPoly(patch, [hull], dark, cv2.LINE_AA, SHIFT)
            top_uv = self.camera.model.project(top) - (x0, y0)
            light = tuple(min(255.0, shape.tint * c) for c in ROCK_BGR)
            cv2.fillPoly(
                patch, [np.rint(top_uv * (1 << SHIFT)).astype(np.int32)], light, cv2.LINE_AA, SHIFT
            )
        lit = np.clip(patch * self.gain[y0:y1, x0:x1, None] + 0.5, 0, 255).astype(np.uint8)
        if r > 0:
            lit = cv2.GaussianBlur(lit, (2 * r + 1, 2 * r + 1), self.blur_sigma_px)
        bx0, by0 = box[0] - x0, box[1] - y0
        self.image[box[1] : box[3], box[0] : box[2]] = lit[
            by0 : by0 + box[3] - box[1], bx0 : bx0 + box[2] - box[0]
        ]

    def move_rocks(self, rocks: Sequence[Pose]) -> list[Box]:
        """Redraw the background where rocks moved; return the boxes that changed."""
        dirty: list[Box] = []
        for i, (old, new) in enumerate(zip(self._rock_poses, rocks, strict=False)):
            if (
                abs(old.x - new.x) < 1e-4
                and abs(old.y - new.y) < 1e-4
                and abs(old.theta - new.theta) < 1e-3
            ):
                continue
            for box in (self._rock_box(i, old), self._rock_box(i, new)):
                if box is not None:
                    dirty.append(box)
            self._rock_poses[i] = new
        dirty = merge(dirty)
        for box in dirty:
            self.update(box)
        return dirty
