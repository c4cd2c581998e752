"""Headless synthetic frames of the arena as the overhead webcam sees it (numpy + OpenCV).

Frames are 8-bit BGR, as a colour webcam delivers them: the plate is found by its colour
(a saturated plate on a grey floor and a dark, neutral robot), which a grey image would reduce to a
brightness threshold that uneven lighting breaks. Only the robot's small region is redrawn
each frame, so colour costs little over grey.

How a frame is made (the errors the paper blames on the webcam's distortion and on
detection noise need both to be modelled):

- The static background is made once (``background``): the floor texture (tiles,
  mottling, stones as taped bumps) lives in world coordinates and is sampled through the
  per-pixel rays of the distorted camera (``cv2.remap``); walls and rocks are projected
  with the same model and drawn with ``cv2.fillPoly``; then uneven lighting and optional
  optics blur.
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

from sandbox.sensing.vision.background import StaticBackground, clip_box
from sandbox.sensing.vision.camera import Camera, CameraSpec, FloatArray
from sandbox.sensing.vision.effects import (
    AutoGain,
    SensorFrame,
    SensorNoise,
    full_frame,
)
from sandbox.sensing.vision.occluders import fill_polygon, project_occluders
from sandbox.sensing.vision.robot_draw import draw_robot, merge, overlap
from sandbox.sensing.vision.scene import (
    CHECKER_DARK,
    CHECKER_LIGHT,
    NoiseBank,
)
from sandbox.sensing.vision.shapes import (
    CHASSIS_SIDE_BGR,
    CHASSIS_TOP_BGR,
    TRACK_BGR,
    Box,
    Colour,
    Image,
    RobotShape,
    polygon_centroid,
    rocket_plate,
)
from sandbox.world.level import Level
from sandbox.world.types import Pose

__all__ = [
    "CHECKER_DARK",
    "CHECKER_LIGHT",
    "FrameRenderer",
    "Image",
    "polygon_centroid",
    "render_frame",
    "rocket_plate",
]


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

        self._static = StaticBackground(level, camera, rng)
        self._background = self._static.image
        self._gain = self._static.gain
        self._blur_r = self._static.blur_radius
        self._mean_level = float(self._background.mean())
        margin = 32
        self.webcam = self.spec.webcam_effects
        self._noise = NoiseBank(
            (self._h + margin, self._w + margin, 3),
            0.0 if self.webcam else self.spec.noise_sigma,
            rng,
        )
        self._sensor_noise = SensorNoise(self._h, self._w, rng) if self.webcam else None
        self.auto_gain = AutoGain(self.spec, float(self._background.mean()))
        self._frame = self._background.copy()
        self._noise.apply(self._frame)
        self._offset_seed = int(rng.integers(2**62))
        self.reset_noise()
        self._occluders = self.spec.occluders
        self._last_capture: SensorFrame | None = None
        self._occluder_boxes: list[Box] = []
        self._line_time_s = self.spec.rolling_shutter_s / max(self._h, 1)
        self._prev_box: Box | None = None
        plate = self.spec.plate_bgr
        self._colours: tuple[Colour, Colour, Colour, Colour] = (
            TRACK_BGR,
            CHASSIS_SIDE_BGR,
            CHASSIS_TOP_BGR,
            (float(plate[0]), float(plate[1]), float(plate[2])),
        )

    def reset_noise(self) -> None:
        """Restart the per-frame noise offsets (a run replays the same noise after a reset)."""
        stream = np.random.default_rng(self._offset_seed)
        self._noise.rng = stream
        if self._sensor_noise is not None:
            self._sensor_noise.rng = stream
        self.auto_gain.reset()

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

    # ----------------------------------------------------------------- robot

    def _clip_box(self, uv: FloatArray, margin: int) -> Box | None:
        return clip_box(uv, margin, self._w, self._h)

    def project_robot(
        self, pose: Pose, rate: tuple[float, float, float] | None = None
    ) -> FloatArray | None:
        """The robot's outline points in pixels (N, 2), or None when not in view.

        The points are ``shape.points`` placed at ``pose`` and projected with
        ``cv2.projectPoints`` (the true model); the robot is not in view when its centre
        lies behind the camera or outside the radius where the distortion model holds.
        With a rolling shutter and the world ``rate`` (vx [m/s], vy [m/s], r [rad/s]),
        each point is moved to where the robot was when its row was read.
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
        uv = np.asarray(
            cv2.projectPoints(world, self._rvec, self._tvec, self._k, self._dist)[0],
            dtype=np.float64,
        ).reshape(-1, 2)
        if rate is None or self._line_time_s <= 0:
            return uv
        # Rolling shutter: a point on row v is read (v - v_ref) line times after the row
        # the pose belongs to; move it along the rigid-body velocity for that time.
        v_ref = uv[self.shape.plate_slice.start :, 1].mean()
        dt = (uv[:, 1] - v_ref) * self._line_time_s
        vx, vy, wz = rate
        world[:, 0] += (vx - wz * (world[:, 1] - pose.y)) * dt
        world[:, 1] += (vy + wz * (world[:, 0] - pose.x)) * dt
        moved = cv2.projectPoints(world, self._rvec, self._tvec, self._k, self._dist)[0]
        return np.asarray(moved, dtype=np.float64).reshape(-1, 2)

    # ----------------------------------------------------------------- frames

    def render(
        self,
        robot: Pose | Sequence[Pose] | None,
        rocks: Sequence[Pose] | None = None,
        *,
        t: float = 0.0,
        rates: Sequence[tuple[float, float, float]] | None = None,
    ) -> Image:
        """Render the next frame and return it whole (see :meth:`capture`)."""
        return full_frame(self.capture(robot, rocks, t=t, rates=rates))

    def capture(
        self,
        robot: Pose | Sequence[Pose] | None,
        rocks: Sequence[Pose] | None = None,
        *,
        t: float = 0.0,
        rates: Sequence[tuple[float, float, float]] | None = None,
    ) -> Image | SensorFrame:
        """Render the next frame.

        Args:
            robot: the robot's true pose, or several sub-poses over the exposure (motion
                blur: the frame shows their average), or None for no robot.
            rocks: current rock poses in the level's order (None: unchanged).
            t: the frame's time, for the occluders' windows [s].
            rates: world velocities (vx, vy, r) of the sub-poses, for the rolling shutter.

        Returns:
            The frame, (H, W, 3) uint8 BGR, valid until the next call (copy it to keep
            it): a read-only view of the renderer's buffer (ideal camera), or a
            :class:`SensorFrame` that makes its pixels where they are read (webcam).
        """
        frame = self._frame
        dirty = self._static.move_rocks(rocks) if rocks is not None else []
        poses: Sequence[Pose] = (
            () if robot is None else (robot,) if isinstance(robot, Pose) else robot
        )
        rate_list = list(rates) if rates is not None else [None] * len(poses)
        uvs = [
            uv
            for uv in (self.project_robot(p, q) for p, q in zip(poses, rate_list, strict=True))
            if uv is not None
        ]
        box: Box | None = None
        if uvs:
            box = self._clip_box(uvs[0] if len(uvs) == 1 else np.concatenate(uvs), 1 + self._blur_r)
        occluded = project_occluders(
            self._occluders,
            self.camera.model,
            poses[0] if poses else None,
            self.shape.plate,
            self.spec.plate_height_m,
            t,
        )
        occ_boxes = [b for b in (self._clip_box(uv, 2) for uv, _ in occluded) if b is not None]
        dirty = dirty + self._occluder_boxes + occ_boxes
        self._occluder_boxes = occ_boxes
        if self.refresh == "full":
            np.copyto(frame, self._background)
            regions: list[Box] = [(0, 0, self._w, self._h)]
        else:
            prev = self._prev_box
            if prev is None or box is None or dirty or not overlap(prev, box):
                regions = merge([b for b in (prev, box) if b is not None] + dirty)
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
        for uv, colour in occluded:
            fill_polygon(frame, uv, colour, (0, 0))
        self._prev_box = box
        if self._sensor_noise is not None:
            gain = self.auto_gain.update(self._mean_level)
            level = self.spec.brightness * gain
            offset = self._sensor_noise.offset()
            self._last_capture = SensorFrame(
                frame, self.spec, self._sensor_noise, offset, level, gain
            )
            return self._last_capture
        for x0, y0, x1, y1 in regions:
            self._noise.apply(frame[y0:y1, x0:x1])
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
            draw_robot(target, self.shape, self._colours, uvs[0], (x0, y0), gain)
        else:
            acc = np.zeros(target.shape, np.uint16)
            back = self._background[y0:y1, x0:x1]
            for uv in uvs:
                buf = back.copy()
                draw_robot(buf, self.shape, self._colours, uv, (x0, y0), gain)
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
        """A copy of the current (delivered) frame."""
        if self._last_capture is not None:
            return self._last_capture.full().copy()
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
