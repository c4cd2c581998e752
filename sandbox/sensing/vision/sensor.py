"""The vision pose sensor: a simulated webcam closing the loop (the paper's section V).

:class:`VisionSensor` implements ``sandbox.sensing.pose.PoseSensor``. It is called at every
control step with the true state. It captures a frame at the camera's frame rate (frame
k at t_k = k / fps; the exposure ends at t_k), renders the robot at its true pose at that
time (interpolated between the control steps it has seen), detects the plate, and
releases the measurement ``latency_frames`` frames later (at t_k + latency / fps).
Between releases the estimate is held (``fresh=False``); when the plate is not found the
last estimate is held and ``detected=False``.

Latency compensation is a hook: a :class:`LatencyCompensator` gets each released
measurement with its capture time and predicts the pose at the current time.
:class:`ConstantVelocityCompensator` (used when ``CameraSpec.latency_compensation`` is
set) extrapolates the motion between the last two measurements; a compensator that
integrates the wheel commands can replace it.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Protocol

import numpy as np

from sandbox.backends import RobotState
from sandbox.sensing.pose import SensorReading
from sandbox.sensing.vision.calibration import Calibration, CalibrationError
from sandbox.sensing.vision.calibration_cache import cached_calibration
from sandbox.sensing.vision.camera import Camera, CameraSpec
from sandbox.sensing.vision.detect import Detection, HeadingUnwrapper, PlateDetector
from sandbox.sensing.vision.render import FrameRenderer, Image
from sandbox.world.level import Arena, Level
from sandbox.world.types import Pose, Twist

_EPS_S = 1e-9
_BLUR_STEP_PX = 0.5
"""Motion blur uses about one sub-pose per half pixel of motion over the exposure."""


class LatencyCompensator(Protocol):
    """Predicts the pose at the current time from delayed measurements."""

    def reset(self, pose: Pose) -> None:
        """Start a run at ``pose``."""
        ...

    def update(self, t_capture: float, pose: Pose) -> None:
        """A measurement of the pose at ``t_capture`` [s] has arrived."""
        ...

    def predict(self, t: float, held: Pose) -> Pose:
        """The estimate for time ``t`` [s]; ``held`` is the last measurement."""
        ...


class ConstantVelocityCompensator:
    """Extrapolate the last two measurements at constant world velocity.

    Args:
        max_horizon_s: never extrapolate further than this past the last capture [s]
            (when detection is lost the estimate then stops).
    """

    def __init__(self, max_horizon_s: float = 0.3) -> None:
        self.max_horizon_s = max_horizon_s
        self._last: tuple[float, Pose] | None = None
        self._rate = (0.0, 0.0, 0.0)

    def reset(self, pose: Pose) -> None:
        """Forget the motion."""
        self._last = None
        self._rate = (0.0, 0.0, 0.0)

    def update(self, t_capture: float, pose: Pose) -> None:
        """Update the velocity from the previous measurement."""
        if self._last is not None and t_capture > self._last[0] + _EPS_S:
            t0, p0 = self._last
            dt = t_capture - t0
            self._rate = ((pose.x - p0.x) / dt, (pose.y - p0.y) / dt, (pose.theta - p0.theta) / dt)
        self._last = (t_capture, pose)

    def predict(self, t: float, held: Pose) -> Pose:
        """``held`` moved on by the velocity for the time since its capture."""
        if self._last is None:
            return held
        dt = min(max(t - self._last[0], 0.0), self.max_horizon_s)
        vx, vy, vr = self._rate
        return Pose(held.x + vx * dt, held.y + vy * dt, held.theta + vr * dt)


def advance_pose(pose: Pose, twist: Twist, dt: float) -> Pose:
    """The pose after ``dt`` [s] (negative: before) at a constant body twist (exact arc)."""
    theta1 = pose.theta + twist.r * dt
    if abs(twist.r * dt) < 1e-9:
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        return Pose(
            pose.x + (twist.u * c - twist.v * s) * dt,
            pose.y + (twist.u * s + twist.v * c) * dt,
            theta1,
        )
    s0, c0 = math.sin(pose.theta), math.cos(pose.theta)
    s1, c1 = math.sin(theta1), math.cos(theta1)
    r = twist.r
    return Pose(
        pose.x + (twist.u * (s1 - s0) + twist.v * (c1 - c0)) / r,
        pose.y + (-twist.u * (c1 - c0) + twist.v * (s1 - s0)) / r,
        theta1,
    )


@dataclass(frozen=True, slots=True)
class _Pending:
    release_s: float
    capture_s: float
    detection: Detection | None


@functools.lru_cache(maxsize=8)
def auto_calibration(camera: CameraSpec, arena: Arena) -> Calibration:
    """Calibrate ``camera`` once per (camera, arena) with a fixed seed (memoised).

    The result depends on its inputs only, so a run stays a function of its level and
    seed; the cache saves the seconds of ``calibrate`` per run, and the one on disk
    (:mod:`~sandbox.sensing.vision.calibration_cache`) those of every start after the first.
    """
    return cached_calibration(camera, arena)


class VisionSensor:
    """A webcam above the arena, read back with OpenCV: a ``PoseSensor``.

    Args:
        level: the level (arena, stones, robot, start pose).
        camera: the camera.
        rng: the random stream (textures, noise).
        calibration: the calibration used to map pixels to metres; None: as
            ``camera.calibration`` says (``"auto"``: :func:`auto_calibration`,
            ``"none"``: uncalibrated, the nominal pinhole model with a known mounting
            position and no distortion or tilt; otherwise the file it names).
        compensator: a latency compensator; None: a constant-velocity one when
            ``camera.latency_compensation`` is set, else none.
        refresh: the renderer's noise refresh (``"roi"`` or ``"full"``).

    Raises:
        CalibrationError: the calibration's image size does not match the camera's.
    """

    def __init__(
        self,
        level: Level,
        camera: CameraSpec,
        rng: np.random.Generator,
        calibration: Calibration | None = None,
        *,
        compensator: LatencyCompensator | None = None,
        refresh: Literal["roi", "full"] = "roi",
    ) -> None:
        self.spec = camera
        self.camera = Camera(camera, level.arena)
        self.renderer = FrameRenderer(level, self.camera, rng, refresh=refresh)
        if calibration is None and camera.calibration == "auto":
            calibration = auto_calibration(camera, level.arena)
        elif calibration is None and camera.calibration != "none":
            calibration = Calibration.load(Path(camera.calibration))
        if calibration is not None and (
            calibration.image_width_px != camera.width_px
            or calibration.image_height_px != camera.height_px
        ):
            size = f"{calibration.image_width_px} x {calibration.image_height_px}"
            raise CalibrationError(
                f"calibration is for {size} px, "
                f"the camera gives {camera.width_px} x {camera.height_px} px"
            )
        self.calibration = calibration
        model = calibration.model() if calibration is not None else self.camera.nominal_model
        self.detector = PlateDetector(model, camera, level.robot)
        if compensator is None and camera.latency_compensation:
            compensator = ConstantVelocityCompensator()
        self.compensator = compensator
        self._scale_px_per_m = camera.focal_px / max(camera.height_m - camera.plate_height_m, 1e-6)
        self._plate_radius_m = self.renderer.shape.radius_m
        self._unwrap = HeadingUnwrapper()
        self._history: deque[RobotState] = deque(maxlen=16)
        self._pending: deque[_Pending] = deque()
        self._frame_index: int | None = None
        self._estimate = Pose(*level.start_pose_rad)
        self._detected = True
        self._has_frame = False
        self.last_detection: Detection | None = None
        """The most recent detection released (None: none yet, or not detected)."""
        self.frames_captured = 0
        """Frames captured since the last reset."""
        self.frames_released = 0
        """Frames whose measurement (or lack of one) has reached the controller."""
        self.frames_detected = 0
        """Released frames in which the robot was found."""
        self.reset(self._estimate)

    def reset(self, pose: Pose) -> None:
        """Start a run with the robot at ``pose`` (the estimate until the first measurement)."""
        self._estimate = pose
        self._detected = True
        self._unwrap.reset(pose.theta)
        self._history.clear()
        self._pending.clear()
        self._frame_index = None
        self.detector.reset()
        self.last_detection = None
        self.frames_captured = 0
        self.frames_released = 0
        self.frames_detected = 0
        if self.compensator is not None:
            self.compensator.reset(pose)

    @property
    def last_frame(self) -> Image | None:
        """A copy of the most recent frame (H, W, 3) BGR, or None before the first."""
        return self.renderer.copy_frame() if self._has_frame else None

    def render(self, pose: Pose, rocks: list[Pose] | None = None) -> Image:
        """Render (a copy of) a frame with the robot at the true ``pose``, no motion blur."""
        self._has_frame = True
        return self.renderer.render(pose, rocks).copy()

    def measure(self, state: RobotState, rocks: list[Pose]) -> SensorReading:
        """The estimate available to the controller at ``state.t``."""
        t = state.t
        self._history.append(state)
        fps = self.spec.fps
        if self._frame_index is None:
            self._frame_index = math.ceil(t * fps - 1e-6)
        while self._frame_index / fps <= t + _EPS_S:
            self._capture(self._frame_index / fps, rocks)
            self._frame_index += 1
        fresh = False
        while self._pending and self._pending[0].release_s <= t + _EPS_S:
            item = self._pending.popleft()
            self.last_detection = item.detection
            self.frames_released += 1
            if item.detection is None:
                self._detected = False
                continue
            d = item.detection
            self._estimate = Pose(d.x_m, d.y_m, self._unwrap.update(d.theta_rad))
            self._detected = True
            self.frames_detected += 1
            fresh = True
            if self.compensator is not None:
                self.compensator.update(self._effective_time(item.capture_s), self._estimate)
        pose = self._estimate
        if self.compensator is not None:
            pose = self.compensator.predict(t, pose)
        return SensorReading(pose, fresh=fresh, detected=self._detected)

    @property
    def detection_rate(self) -> float | None:
        """Fraction of the released frames in which the robot was found (None: no frame)."""
        if self.frames_released == 0:
            return None
        return self.frames_detected / self.frames_released

    def _effective_time(self, capture_s: float) -> float:
        """The instant a frame's (motion-averaged) pose refers to: mid-exposure."""
        return capture_s - 0.5 * self.spec.exposure_s if self.spec.motion_blur else capture_s

    def _capture(self, t_frame: float, rocks: list[Pose]) -> None:
        poses = self.exposure_poses(t_frame)
        frame = self.renderer.render(poses, rocks)
        self._has_frame = True
        self.frames_captured += 1
        detection = self.detector.detect(frame)
        self._pending.append(_Pending(t_frame + self.spec.latency_s, t_frame, detection))

    def exposure_poses(self, t_frame: float) -> list[Pose]:
        """The true poses the frame at ``t_frame`` [s] averages over its exposure.

        One pose at ``t_frame`` without motion blur; otherwise sub-poses at the
        mid-points of equal slices of [t_frame - exposure, t_frame], about one per half
        pixel of motion of the plate's rim.
        """
        if not self.spec.motion_blur:
            return [self.pose_at(t_frame)]
        exposure = self.spec.exposure_s
        state = self._history[-1]
        speed = math.hypot(state.twist.u, state.twist.v) + abs(state.twist.r) * self._plate_radius_m
        motion_px = speed * exposure * self._scale_px_per_m
        n = min(max(math.ceil(motion_px / _BLUR_STEP_PX), 1), self.spec.max_blur_subframes)
        return [self.pose_at(t_frame - exposure * (i + 0.5) / n) for i in range(n)]

    def pose_at(self, t: float) -> Pose:
        """The true pose at time ``t`` [s], from the states seen so far.

        Linear interpolation between the bracketing control steps; outside them, the
        nearest state moved along its twist.
        """
        history = self._history
        if not history:
            return self._estimate
        first, last = history[0], history[-1]
        if t >= last.t:
            return advance_pose(last.pose, last.twist, t - last.t)
        if t <= first.t:
            return advance_pose(first.pose, first.twist, t - first.t)
        for i in range(len(history) - 1, 0, -1):
            a, b = history[i - 1], history[i]
            if a.t <= t <= b.t:
                w = (t - a.t) / (b.t - a.t) if b.t > a.t else 1.0
                pa, pb = a.pose, b.pose
                return Pose(
                    pa.x + w * (pb.x - pa.x),
                    pa.y + w * (pb.y - pa.y),
                    pa.theta + w * (pb.theta - pa.theta),
                )
        return last.pose
