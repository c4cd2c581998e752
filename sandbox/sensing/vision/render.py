"""Headless synthetic frames of the arena as the overhead webcam sees it (numpy + OpenCV).

Frames are 8-bit BGR, as a colour webcam delivers them: the plate is found by its colour
(a saturated plate on a grey floor and a dark, neutral robot), which a grey image would reduce to a
brightness threshold that uneven lighting breaks. Only the robot's small region is redrawn
each frame, so colour costs little over grey.

How a frame is made (ERRATA section 6: the errors the paper blames on the webcam's
distortion and on detection noise need both to be modelled):

- The static background is made once: the floor texture (tiles, mottling, stones as taped
  bumps) lives in world coordinates and is sampled through the per-pixel rays of the
  distorted camera (``cv2.remap``); walls and rocks are projected with the same model and
  drawn with ``cv2.fillPoly``; then uneven lighting and optional optics blur.
- Each frame restores the robot's previous and current bounding boxes from the cached
  background, projects the robot's outline points (tracks, chassis, rocket plate) through
  the distortion model and fills them; motion blur averages the robot drawn at several
  sub-poses over the exposure.
- Sensor noise comes from a precomputed Gaussian noise bank at a random offset per frame,
  added to the redrawn region (``refresh="roi"``, the default) or to the whole frame
  (``refresh="full"``). With ``"roi"``, pixels outside the regions redrawn keep the noise of
  the frame in which they were last drawn: every frame is still a background plus one
  noise sample, but that static part's noise is frozen in time.

Everything random comes from the generator passed in, so the same seed and the same calls
give the same frame bytes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.camera import Camera, CameraSpec, FloatArray
from sandbox.world.level import Arena, Bump, Level, Rock
from sandbox.world.robot import RobotSpec
from sandbox.world.terrain import patch_tint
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

WALL_HEIGHT_M = 0.10
"""Height of the arena walls [m]. Assumption (the paper does not give it)."""
WALL_THICKNESS_M = 0.03
"""Thickness of the arena walls [m]. Assumption."""
TILE_M = 0.40
"""Size of the floor tiles whose seams give the floor structure [m]. Assumption."""
TEXEL_M = 0.004
"""Resolution of the world-space floor texture [m]."""

ARENA_FLOOR_BGR = (168.0, 178.0, 186.0)
LAB_FLOOR_BGR = (92.0, 96.0, 100.0)
WALL_TOP_BGR = (205.0, 208.0, 212.0)
WALL_FACE_BGR = (150.0, 154.0, 160.0)
TAPE_BGR = (150.0, 192.0, 206.0)
ROCK_BGR = (105.0, 112.0, 118.0)
TRACK_BGR = (29.0, 28.0, 29.0)
CHASSIS_SIDE_BGR = (32.0, 42.0, 32.0)
CHASSIS_TOP_BGR = (50.0, 92.0, 50.0)
PATCH_GAIN = 215.0
"""A terrain patch's tint [0-1] times this is its floor colour [0-255]."""
CHECKER_DARK = 25.0
CHECKER_LIGHT = 225.0


# --------------------------------------------------------------------------- geometry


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


# --------------------------------------------------------------------------- background


def _smooth_field(
    shape: tuple[int, int], cells: tuple[int, int], rng: np.random.Generator
) -> NDArray[np.float32]:
    """A smooth random field of unit standard deviation: coarse noise resized (cubic)."""
    coarse = rng.standard_normal((max(cells[1], 2), max(cells[0], 2))).astype(np.float32)
    field = cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)
    std = float(field.std())
    result = np.asarray(field / std if std > 0 else field, dtype=np.float32)
    return result


class _Texture:
    """A world-space floor texture: texel (i, j) is world (x0 + i t, y0 + j t)."""

    def __init__(self, x0: float, y0: float, x1: float, y1: float) -> None:
        self.x0, self.y0 = x0, y0
        self.cols = math.ceil((x1 - x0) / TEXEL_M) + 1
        self.rows = math.ceil((y1 - y0) / TEXEL_M) + 1
        self.image = np.zeros((self.rows, self.cols, 3), np.float32)

    def to_texel(self, xy: FloatArray) -> FloatArray:
        result: FloatArray = (xy - (self.x0, self.y0)) / TEXEL_M
        return result

    def fixed(self, xy: FloatArray) -> NDArray[np.int32]:
        return np.rint(self.to_texel(xy) * (1 << SHIFT)).astype(np.int32)


def _floor(
    camera: Camera,
    level_arena: Arena,
    bumps: Sequence[Bump],
    rng: np.random.Generator,
    patches: Sequence[tuple[FloatArray, Colour]] = (),
) -> NDArray[np.float32]:
    """The floor seen through the camera, float BGR (H, W, 3), before lighting.

    ``patches`` are terrain patches as (polygon (n, 2) [m], BGR colour), painted over the
    arena floor in order, under its mottling and seams.
    """
    spec = camera.spec
    floor_xy = camera.floor_points(0.0)
    finite = np.isfinite(floor_xy).all(axis=-1)
    lo = floor_xy[finite].min(axis=0) - 0.1
    hi = floor_xy[finite].max(axis=0) + 0.1
    tex = _Texture(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    shape = (tex.rows, tex.cols)
    strength = spec.floor_texture
    w, h = level_arena.width_m, level_arena.height_m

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
        mottle += weight * _smooth_field(shape, cells, rng)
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
    texel = tex.to_texel(floor_xy).astype(np.float32)
    floor = cv2.remap(
        tex.image, texel[..., 0], texel[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )
    return np.asarray(floor, dtype=np.float32)


def _fill_world_polygon(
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


def _draw_walls(image: NDArray[np.float32], camera: Camera, arena: Arena) -> None:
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
        _fill_world_polygon(image, camera, densify(face, 0.02), WALL_FACE_BGR)
    for x0, x1, y0, y1 in boxes:
        top = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
        _fill_world_polygon(image, camera, densify(top, 0.02), WALL_TOP_BGR)


def _lighting(camera: Camera, strength: float, rng: np.random.Generator) -> NDArray[np.float32]:
    """Gain per pixel (H, W): vignetting, a lamp gradient and soft blobs, mean about 1."""
    hgt, wid = camera.height, camera.width
    u = np.linspace(-1.0, 1.0, wid, dtype=np.float32)[None, :]
    v = np.linspace(-1.0, 1.0, hgt, dtype=np.float32)[:, None] * (hgt / wid)
    r2 = (u * u + v * v) / (1.0 + (hgt / wid) ** 2)
    angle = float(rng.uniform(0.0, 2.0 * math.pi))
    gradient = math.cos(angle) * u + math.sin(angle) * v
    blobs = _smooth_field((hgt, wid), (5, 4), rng)
    gain = 1.05 - 0.35 * strength * r2 + 0.12 * strength * gradient + 0.06 * strength * blobs
    result: NDArray[np.float32] = np.clip(gain, 0.3, 1.5).astype(np.float32)
    return result


class _RockShape:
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
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        off = np.array([pose.x, pose.y, 0.0])
        return self.base @ rot + off, self.top @ rot + off


# --------------------------------------------------------------------------- noise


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


# --------------------------------------------------------------------------- renderer


def _patch_bgr(tint: tuple[float, float, float]) -> Colour:
    """A terrain tint (red, green, blue) [0-1] as a floor colour, BGR [0-255].

    Dimmed to the arena floor's brightness; the tints' low chroma keeps every patch far
    from the plate's saturation, so the detector's threshold never picks one up.
    """
    r, g, b = tint
    return (PATCH_GAIN * b, PATCH_GAIN * g, PATCH_GAIN * r)


def _scaled(colour: Colour, gain: float) -> Colour:
    return (
        min(colour[0] * gain, 255.0),
        min(colour[1] * gain, 255.0),
        min(colour[2] * gain, 255.0),
    )


def _overlap(a: Box, b: Box) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _merge(boxes: list[Box]) -> list[Box]:
    """Union overlapping boxes until none overlap."""
    out = list(boxes)
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                if _overlap(a, b):
                    out[i] = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out


class FrameRenderer:
    """Renders the camera's frames of a level: static background cached, robot redrawn.

    Args:
        level: the level (arena, walls, stones, robot geometry).
        camera: the camera (true model; its spec sets noise, lighting, plate colour).
        rng: the random stream for the textures, rock shapes and noise.
        refresh: ``"roi"`` adds fresh noise only where the frame is redrawn (fast);
            ``"full"`` refreshes the whole frame's noise every frame.
    """

    def __init__(
        self,
        level: Level,
        camera: Camera,
        rng: np.random.Generator,
        *,
        refresh: Literal["roi", "full"] = "roi",
    ) -> None:
        self.camera = camera
        self.spec: CameraSpec = camera.spec
        self.refresh = refresh
        self.shape = RobotShape(level.robot, self.spec.plate_height_m)
        self._rng = rng
        model = camera.model
        self._k = model.camera_matrix
        self._dist = model.dist_coeffs
        self._rvec = model.rvec
        self._tvec = model.translation.copy()
        self._rot_rows = tuple(tuple(float(v) for v in row) for row in model.rotation)
        # The robot is drawn only when its centre lies well inside the radius where the
        # distortion model is valid (a margin for the robot's own size).
        r_valid = math.sqrt(model.valid_r2)
        r_robot = self.shape.radius_m / max(
            float(model.position[2]) - self.spec.plate_height_m, 1e-6
        )
        self._view_r2 = max(r_valid - 1.5 * r_robot, 0.0) ** 2
        self._w, self._h = camera.width, camera.height
        sigma = self.spec.optics_blur_sigma_px
        self._blur_r = math.ceil(3 * sigma) if sigma > 0 else 0

        bumps = [s for s in level.stones if isinstance(s, Bump)]
        rocks = [s for s in level.stones if isinstance(s, Rock)]
        patches = [
            (np.asarray(p.points_m, dtype=np.float64), _patch_bgr(patch_tint(p, level.robot)))
            for p in level.terrain
        ]
        scene = _floor(camera, level.arena, bumps, rng, patches)
        if level.arena.walls:
            _draw_walls(scene, camera, level.arena)
        self._scene_base = scene
        self._gain = _lighting(camera, self.spec.lighting_unevenness, rng)
        self._rock_shapes = [_RockShape(r, rng) for r in rocks]
        self._rock_poses = [Pose(r.x_m, r.y_m, 0.0) for r in rocks]
        self._background = np.zeros((self._h, self._w, 3), np.uint8)
        self._update_background((0, 0, self._w, self._h))
        margin = 32
        self._noise = NoiseBank((self._h + margin, self._w + margin, 3), self.spec.noise_sigma, rng)
        self._frame = self._background.copy()
        self._noise.apply(self._frame)
        self._prev_box: Box | None = None
        plate = self.spec.plate_bgr
        self._colours: tuple[Colour, Colour, Colour, Colour] = (
            TRACK_BGR,
            CHASSIS_SIDE_BGR,
            CHASSIS_TOP_BGR,
            (float(plate[0]), float(plate[1]), float(plate[2])),
        )

    # ----------------------------------------------------------------- background

    @property
    def background(self) -> Image:
        """The static background (floor, walls, stones, lighting), no noise; read-only."""
        view = self._background.view()
        view.flags.writeable = False
        return view

    @property
    def gain(self) -> NDArray[np.float32]:
        """The lighting gain per pixel (H, W) [-]."""
        return self._gain

    def _rock_box(self, index: int, pose: Pose) -> Box | None:
        base, top = self._rock_shapes[index].world(pose)
        pts = np.concatenate([base, top])
        if not self.camera.model.visible(pts).all():
            return None
        return self._clip_box(self.camera.model.project(pts), 2 + self._blur_r)

    def _update_background(self, box: Box) -> None:
        """Recompose the background inside ``box``: scene, rocks, lighting, optics blur."""
        r = self._blur_r
        x0, y0 = max(box[0] - r, 0), max(box[1] - r, 0)
        x1, y1 = min(box[2] + r, self._w), min(box[3] + r, self._h)
        patch = self._scene_base[y0:y1, x0:x1].copy()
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
        lit = np.clip(patch * self._gain[y0:y1, x0:x1, None] + 0.5, 0, 255).astype(np.uint8)
        if r > 0:
            lit = cv2.GaussianBlur(lit, (2 * r + 1, 2 * r + 1), self.spec.optics_blur_sigma_px)
        bx0, by0 = box[0] - x0, box[1] - y0
        self._background[box[1] : box[3], box[0] : box[2]] = lit[
            by0 : by0 + box[3] - box[1], bx0 : bx0 + box[2] - box[0]
        ]

    def _move_rocks(self, rocks: Sequence[Pose]) -> list[Box]:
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
        dirty = _merge(dirty)
        for box in dirty:
            self._update_background(box)
        return dirty

    # ----------------------------------------------------------------- robot

    def _clip_box(self, uv: FloatArray, margin: int) -> Box | None:
        lo = uv.min(axis=0)
        hi = uv.max(axis=0)
        x0 = max(math.floor(lo[0]) - margin, 0)
        y0 = max(math.floor(lo[1]) - margin, 0)
        x1 = min(math.ceil(hi[0]) + margin + 1, self._w)
        y1 = min(math.ceil(hi[1]) + margin + 1, self._h)
        if x0 >= x1 or y0 >= y1:
            return None
        return (x0, y0, x1, y1)

    def project_robot(self, pose: Pose) -> FloatArray | None:
        """The robot's outline points in pixels (N, 2), or None when not in view.

        The points are ``shape.points`` placed at ``pose`` and projected with
        ``cv2.projectPoints`` (the true model); the robot is not in view when its centre
        lies behind the camera or outside the radius where the distortion model holds.
        """
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._rot_rows
        t = self._tvec
        h = self.spec.plate_height_m
        xc = r00 * pose.x + r01 * pose.y + r02 * h + t[0]
        yc = r10 * pose.x + r11 * pose.y + r12 * h + t[1]
        zc = r20 * pose.x + r21 * pose.y + r22 * h + t[2]
        if zc <= 1e-3 or (xc * xc + yc * yc) >= self._view_r2 * zc * zc:
            return None
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        world = self.shape.points @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        world += (pose.x, pose.y, 0.0)
        uv = cv2.projectPoints(world, self._rvec, self._tvec, self._k, self._dist)[0]
        return np.asarray(uv, dtype=np.float64).reshape(-1, 2)

    def _draw_robot(
        self, image: Image, uv: FloatArray, origin: tuple[int, int], gain: float
    ) -> None:
        shape = self.shape
        q = np.rint((uv[: shape.plate_slice.start] - origin) * (1 << SHIFT)).astype(np.int32)
        track, side, top, plate = (_scaled(c, gain) for c in self._colours)
        hull_l = cv2.convexHull(q[shape.track_left])
        hull_r = cv2.convexHull(q[shape.track_right])
        hull_c = cv2.convexHull(q[shape.chassis])
        cv2.fillPoly(image, [hull_l, hull_r], track, cv2.LINE_8, SHIFT)
        cv2.fillPoly(image, [hull_c], side, cv2.LINE_8, SHIFT)
        cv2.fillPoly(image, [q[shape.chassis_top]], top, cv2.LINE_8, SHIFT)
        self._draw_plate(image, uv[shape.plate_slice] - origin, plate)

    def _draw_plate(self, image: Image, uv: FloatArray, colour: tuple[float, float, float]) -> None:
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
        alpha = cv2.resize(mask, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA).astype(
            np.float32
        )
        alpha *= 1.0 / 255.0
        patch = image[y0:y1, x0:x1]
        paint = np.empty_like(patch)
        paint[:] = colour
        cv2.blendLinear(patch, paint, 1.0 - alpha, alpha, dst=patch)

    # ----------------------------------------------------------------- frames

    def render(
        self, robot: Pose | Sequence[Pose] | None, rocks: Sequence[Pose] | None = None
    ) -> Image:
        """Render the next frame.

        Args:
            robot: the robot's true pose, or several sub-poses over the exposure (motion
                blur: the frame shows their average), or None for no robot.
            rocks: current rock poses in the level's order (None: unchanged).

        Returns:
            The frame, (H, W, 3) uint8 BGR. A read-only view of the renderer's buffer,
            valid until the next call: copy it to keep it.
        """
        frame = self._frame
        dirty = self._move_rocks(rocks) if rocks is not None else []
        poses: Sequence[Pose] = (
            () if robot is None else (robot,) if isinstance(robot, Pose) else robot
        )
        uvs = [uv for uv in (self.project_robot(p) for p in poses) if uv is not None]
        box: Box | None = None
        if uvs:
            box = self._clip_box(uvs[0] if len(uvs) == 1 else np.concatenate(uvs), 1 + self._blur_r)
        if self.refresh == "full":
            np.copyto(frame, self._background)
            regions: list[Box] = [(0, 0, self._w, self._h)]
        else:
            prev = self._prev_box
            if prev is None or box is None or dirty or not _overlap(prev, box):
                regions = _merge([b for b in (prev, box) if b is not None] + dirty)
            else:
                regions = [
                    (
                        min(prev[0], box[0]),
                        min(prev[1], box[1]),
                        max(prev[2], box[2]),
                        max(prev[3], box[3]),
                    )
                ]
            for x0, y0, x1, y1 in regions:
                frame[y0:y1, x0:x1] = self._background[y0:y1, x0:x1]
        if box is not None:
            self._draw_robots(frame, box, uvs)
        for x0, y0, x1, y1 in regions:
            self._noise.apply(frame[y0:y1, x0:x1])
        self._prev_box = box
        view = frame.view()
        view.flags.writeable = False
        return view

    def _draw_robots(self, frame: Image, box: Box, uvs: list[FloatArray]) -> None:
        x0, y0, x1, y1 = box
        centre = uvs[0][self.shape.plate_slice.start]
        gu = min(max(int(centre[0]), 0), self._w - 1)
        gv = min(max(int(centre[1]), 0), self._h - 1)
        gain = float(self._gain[gv, gu])
        target = frame[y0:y1, x0:x1]
        if len(uvs) == 1:
            self._draw_robot(target, uvs[0], (x0, y0), gain)
        else:
            acc = np.zeros(target.shape, np.uint16)
            back = self._background[y0:y1, x0:x1]
            for uv in uvs:
                buf = back.copy()
                self._draw_robot(buf, uv, (x0, y0), gain)
                acc += buf
            n = len(uvs)
            target[:] = (acc + n // 2) // n
        r = self._blur_r
        if r > 0:
            ex0, ey0 = max(x0 - r, 0), max(y0 - r, 0)
            ex1, ey1 = min(x1 + r, self._w), min(y1 + r, self._h)
            blurred = cv2.GaussianBlur(
                frame[ey0:ey1, ex0:ex1], (2 * r + 1, 2 * r + 1), self.spec.optics_blur_sigma_px
            )
            target[:] = blurred[y0 - ey0 : y1 - ey0, x0 - ex0 : x1 - ex0]

    def copy_frame(self) -> Image:
        """A copy of the current frame."""
        return self._frame.copy()


def render_frame(
    level: Level,
    camera: CameraSpec | Camera,
    pose: Pose | Sequence[Pose] | None,
    rng: np.random.Generator,
    rocks: Sequence[Pose] | None = None,
) -> Image:
    """One frame of ``level`` with the robot at ``pose`` (for viewing, e.g. a frames command).

    Builds the background each call (tens of milliseconds); to render many frames, make
    one :class:`FrameRenderer` and call its ``render``.

    Args:
        level: the level.
        camera: the camera spec (or a built camera).
        pose: the robot's true pose, sub-poses for motion blur, or None.
        rng: the random stream.
        rocks: rock poses (None: where the level puts them).

    Returns:
        A new (H, W, 3) uint8 BGR image, noise over the whole frame.
    """
    cam = camera if isinstance(camera, Camera) else Camera(camera, level.arena)
    renderer = FrameRenderer(level, cam, rng, refresh="full")
    return renderer.render(pose, rocks).copy()
