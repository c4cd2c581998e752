"""The vision pose sensor: a simulated webcam closing the loop (the paper's section V).

:class:`VisionSensor` implements ``sandbox.sensing.pose.PoseSensor``. It is called at every
control step with the true state. It captures a frame at the camera's frame rate (frame
k at t_k = k / fps; the exposure ends at t_k), renders the robot at its true pose at that
time (interpolated between the control steps it has seen), detects the plate, and
releases the measurement ``latency_frames`` frames later (at t_k + latency / fps).
Between releases the estimate is held (``fresh=False``); when the plate is not found the
last estimate is held and ``detected=False``.

With ``[sensor] estimator = "ekf"`` the estimate is instead a :class:`~sandbox.sensing.
vision.estimator.PoseEkf`'s: predicted every control step from the wheel speeds, each
released pose fused at the instant its frame refers to (mid-exposure, at the plate's
rolling-shutter row), gated by its Mahalanobis distance. A detection that fails the plate
checks, or whose heading jumps further than the robot can turn since the last accepted
one, is flagged (``valid=False``) and not used; an estimate without a filter then holds.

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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from sandbox.backends import RobotState
from sandbox.sensing.pose import SensorReading
from sandbox.sensing.vision.calibration import Calibration, CalibrationError
from sandbox.sensing.vision.calibration_cache import cached_calibration
from sandbox.sensing.vision.camera import Camera, CameraSpec
from sandbox.sensing.vision.compensation import ConstantVelocityCompensator, LatencyCompensator
from sandbox.sensing.vision.detect import Detection, HeadingUnwrapper, PlateDetector
from sandbox.sensing.vision.effects import full_frame
from sandbox.sensing.vision.estimator import Fusion, PoseEkf, advance_pose
from sandbox.sensing.vision.render import FrameRenderer, Image
from sandbox.world.level import Arena, Level
from sandbox.world.types import Pose, wrap_angle

__all__ = ["ConstantVelocityCompensator", "FrameRecord", "VisionSensor", "advance_pose"]

HEADING_MARGIN_RAD = 0.5
"""Heading change allowed between accepted measurements beyond the robot's top yaw rate."""

_EPS_S = 1e-9
_BLUR_STEP_PX = 0.5
"""Motion blur uses about one sub-pose per half pixel of motion over the exposure."""


@dataclass(frozen=True, slots=True)
class _Pending:
    release_s: float
    capture_s: float
    effective_s: float
    detection: Detection | None
    truth: Pose
    image: Image | None


@dataclass(frozen=True, slots=True)
class FrameRecord:
    """One frame as the sensor saw it, at its release (for ``skidsteer frames``).

    Attributes:
        index: frame number k (captured at k / fps).
        capture_s: capture time, k / fps [s].
        delivery_s: when its measurement reached the controller [s].
        truth: the true pose at the capture time.
        estimate: the estimate right after the measurement was used.
        detected: the plate was found.
        valid: the measurement passed the checks (and the gate, with a filter).
        image: the frame (H, W, 3) BGR, exactly as the detector read it.
    """

    index: int
    capture_s: float
    delivery_s: float
    truth: Pose
    estimate: Pose
    detected: bool
    valid: bool
    image: Image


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
        self.ekf = (
            PoseEkf(level.robot, level.sensor.ekf) if level.sensor.estimator == "ekf" else None
        )
        robot = level.robot
        self._max_yaw_radps = (
            2.0 * robot.max_wheel_speed_radps * robot.wheel_radius_m / robot.track_gauge_m
        )
        self._last_accepted_s: float | None = None
        self._valid = True
        self._quality = 1.0
        self.frame_listener: Callable[[FrameRecord], None] | None = None
        """Called with every frame at its release (it costs a full frame each)."""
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
        self._valid = True
        self._quality = 1.0
        self._last_accepted_s = None
        self._ekf_started = False
        self.renderer.reset_noise()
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
        ekf = self.ekf
        if ekf is not None:
            if not self._ekf_started:
                ekf.reset(t, self._estimate, state.wheels)
                self._ekf_started = True
            else:
                ekf.predict(t, state.wheels)
        fps = self.spec.fps
        if self._frame_index is None:
            self._frame_index = math.ceil(t * fps - 1e-6)
        while self._frame_index / fps <= t + _EPS_S:
            self._capture(self._frame_index, rocks)
            self._frame_index += 1
        fresh = False
        fusion: Fusion | None = None
        accepted = False
        while self._pending and self._pending[0].release_s <= t + _EPS_S:
            item = self._pending.popleft()
            self.last_detection = item.detection
            self.frames_released += 1
            d = item.detection
            used = False
            if d is None:
                self._detected = False
                self._valid = False
                self._quality = 0.0
            else:
                self._detected = True
                self.frames_detected += 1
                self._quality = d.quality
                self._valid = d.valid and self._plausible(d, item.effective_s)
                if self._valid and ekf is not None:
                    fusion = ekf.update(item.effective_s, Pose(d.x_m, d.y_m, d.theta_rad))
                    used = fusion.accepted
                elif self._valid:
                    self._estimate = Pose(d.x_m, d.y_m, self._unwrap.update(d.theta_rad))
                    used = True
                    if self.compensator is not None:
                        self.compensator.update(item.effective_s, self._estimate)
                if used:
                    self._last_accepted_s = item.effective_s
                    fresh = True
                    accepted = True
            self._notify(item, used)
        if ekf is not None:
            pose = ekf.pose
            p = ekf.covariance
            std = (math.sqrt(p[0, 0]), math.sqrt(p[1, 1]), math.sqrt(p[2, 2]))
            innovation = fusion.innovation if fusion is not None else (0.0, 0.0, 0.0)
            nis = fusion.nis if fusion is not None else 0.0
        else:
            pose = self._estimate
            if self.compensator is not None:
                pose = self.compensator.predict(t, pose)
            std, innovation, nis = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0
        return SensorReading(
            pose,
            fresh=fresh,
            detected=self._detected,
            valid=self._valid,
            quality=self._quality,
            std=std,
            innovation=innovation,
            nis=nis,
            accepted=accepted,
        )

    def _plausible(self, d: Detection, t_meas: float) -> bool:
        """Whether the heading moved no more than the robot can turn since the last fix."""
        if self._last_accepted_s is None:
            reference = self.ekf.pose.theta if self.ekf is not None else self._unwrap.value
            return abs(wrap_angle(d.theta_rad - reference)) <= 0.5 * math.pi
        reference = self.ekf.pose.theta if self.ekf is not None else self._unwrap.value
        elapsed = max(t_meas - self._last_accepted_s, 0.0)
        bound = self._max_yaw_radps * elapsed + HEADING_MARGIN_RAD
        return abs(wrap_angle(d.theta_rad - reference)) <= min(bound, math.pi)

    def flush(self) -> None:
        """Hand the frames captured but not yet delivered to the listener (end of a run).

        Their estimate is not known (NaN) and they count as valid when their detection was.
        """
        while self._pending:
            item = self._pending.popleft()
            d = item.detection
            self._notify(item, d is not None and d.valid, Pose(math.nan, math.nan, math.nan))

    def _notify(self, item: _Pending, used: bool, estimate: Pose | None = None) -> None:
        if self.frame_listener is None or item.image is None:
            return
        if estimate is None:
            estimate = self.ekf.pose if self.ekf is not None else self._estimate
        self.frame_listener(
            FrameRecord(
                round(item.capture_s * self.spec.fps),
                item.capture_s,
                item.release_s,
                item.truth,
                estimate,
                item.detection is not None,
                used,
                item.image,
            )
        )

    @property
    def detection_rate(self) -> float | None:
        """Fraction of the released frames in which the robot was found (None: no frame)."""
        if self.frames_released == 0:
            return None
        return self.frames_detected / self.frames_released

    def _row_delay(self, pose: Pose) -> float:
        """How long before the frame time the plate's row was read (rolling shutter) [s]."""
        readout = self.spec.rolling_shutter_s
        if readout <= 0:
            return 0.0
        point = np.array([[pose.x, pose.y, self.spec.plate_height_m]])
        v = float(self.camera.model.project(point)[0, 1])
        row = min(max(v / max(self.spec.height_px - 1, 1), 0.0), 1.0)
        return readout * (1.0 - row)

    def _capture(self, index: int, rocks: list[Pose]) -> None:
        t_frame = index / self.spec.fps
        delay = self._row_delay(self.pose_at(t_frame))
        poses = self.exposure_poses(t_frame - delay)
        rates = None
        if self.spec.rolling_shutter_s > 0:
            tw = self._history[-1].twist
            rates = []
            for p in poses:
                c, s = math.cos(p.theta), math.sin(p.theta)
                rates.append((tw.u * c - tw.v * s, tw.u * s + tw.v * c, tw.r))
        frame = self.renderer.capture(poses, rocks, t=t_frame, rates=rates)
        self._has_frame = True
        self.frames_captured += 1
        detection = self.detector.detect(frame)
        blur = 0.5 * self.spec.exposure_s if self.spec.motion_blur else 0.0
        image = full_frame(frame).copy() if self.frame_listener is not None else None
        self._pending.append(
            _Pending(
                t_frame + self.spec.latency_s,
                t_frame,
                t_frame - delay - blur,
                detection,
                self.pose_at(t_frame),
                image,
            )
        )

    def exposure_poses(self, t_frame: float) -> list[Pose]:
        """The true poses the frame at ``t_frame`` [s] averages over its exposure.

        One pose at ``t_frame`` without motion blur; otherwise sub-poses at the
        mid-points of equal slices of [t_frame - exposure, t_frame], about one per half
        pixel of motion of the plate's rim. (With a rolling shutter, ``t_frame`` is when
        the plate's row ended its exposure.)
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
