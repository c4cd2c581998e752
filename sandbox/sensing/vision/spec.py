"""The camera's specification as a level file states it (no OpenCV needed to read it).

:class:`CameraSpec` is the ``[sensor.camera]`` table of a level: image size, intrinsics,
lens distortion in OpenCV's order, mounting pose, sensor noise, exposure, frame rate,
latency, and the plate the detector looks for. ``sandbox.sensing.vision.camera`` turns it into
OpenCV's camera model.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from sandbox.sensing.vision.occluders import OccluderSpec

Distortion = tuple[float, float, float, float, float]
ThinPrism = tuple[float, float, float, float]

NOMINAL_EXPOSURE_S = 0.02
"""The exposure at which the scene has its nominal brightness (gain 1, light 1) [s]."""

WEBCAM: dict[str, Any] = {
    "temporal_noise": True,
    "shot_noise": 0.5,
    "jpeg_quality": 75,
    "rolling_shutter_s": 0.03,
    "auto_exposure": True,
    "vignetting": 0.25,
    "optics_blur_sigma_px": 0.7,
    "lens_thin_prism": (0.002, -0.001, 0.0015, 0.001),
    "adaptive_threshold": True,
    "plate_checks": True,
}
"""What ``preset = "webcam"`` sets (fields the level gives itself win)."""


class CameraSpec(BaseModel):
    """An overhead webcam: optics, mounting, sensor, timing and the plate it looks for."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    preset: Literal["ideal", "webcam"] = Field(
        "ideal",
        description=(
            '"ideal": every webcam effect below off (a clean camera whose lens is exactly '
            'the calibration model); "webcam": a USB webcam like the paper\'s: temporal '
            "shot and read noise over the whole frame, JPEG compression, rolling shutter, "
            "auto gain, vignetting, optics blur and thin-prism lens terms, plus the "
            "detector's adaptive threshold and plate checks. Fields given in the level "
            "override the preset."
        ),
    )
    width_px: int = Field(640, ge=16, description="Image width [px].")
    height_px: int = Field(480, ge=16, description="Image height [px].")
    focal_px: float = Field(
        480.0,
        gt=0,
        description=(
            "Focal length fx = fy [px]. 480 px from 3.0 m shows 4.0 m x 3.0 m of floor "
            "without distortion (the 2.4 m x 2.7 m arena with 0.15 m to spare along y); "
            "barrel distortion widens the view further."
        ),
    )
    principal_x_px: float | None = Field(
        None, description="Principal point cx [px]; unset: the image centre (width - 1) / 2."
    )
    principal_y_px: float | None = Field(
        None, description="Principal point cy [px]; unset: the image centre (height - 1) / 2."
    )
    distortion: Distortion = Field(
        (-0.25, 0.07, 0.0004, -0.0003, 0.0),
        description=(
            "Lens distortion in OpenCV order (k1, k2, p1, p2, k3) [-]; the default is a "
            "visibly barrel-distorted webcam."
        ),
    )
    position_x_m: float | None = Field(
        None, description="Optical centre, world x [m]; unset: above the arena centre."
    )
    position_y_m: float | None = Field(
        None, description="Optical centre, world y [m]; unset: above the arena centre."
    )
    height_m: float = Field(3.0, gt=0.2, description="Optical centre above the floor [m].")
    roll_deg: float = Field(
        0.4,
        ge=-10,
        le=10,
        description="Mounting tilt about world x [deg] (unknown to the uncalibrated estimate).",
    )
    pitch_deg: float = Field(
        -0.6,
        ge=-10,
        le=10,
        description="Mounting tilt about world y [deg] (unknown to the uncalibrated estimate).",
    )
    yaw_deg: float = Field(
        0.8,
        ge=-10,
        le=10,
        description="Mounting rotation about world z [deg] (unknown to the uncalibrated estimate).",
    )
    noise_sigma: float = Field(
        2.0, ge=0, description="Sensor noise, standard deviation per channel [grey levels]."
    )
    optics_blur_sigma_px: float = Field(
        0.0,
        ge=0,
        le=3,
        description=(
            "Gaussian blur of the lens and demosaicing [px]; 0 turns it off. Costs about "
            "30 us per frame on the robot's region."
        ),
    )
    temporal_noise: bool = Field(
        False,
        description=(
            "Fresh sensor noise over the whole frame every frame (false: only the redrawn "
            "region gets new noise, the rest keeps the noise it was last drawn with)."
        ),
    )
    shot_noise: float = Field(
        0.0,
        ge=0,
        description=(
            "Shot noise: variance added per grey level of signal [grey levels]; the noise "
            "variance is (noise_sigma g)^2 + shot_noise g I for gain g and level I."
        ),
    )
    jpeg_quality: int = Field(
        0, ge=0, le=100, description="MJPEG compression quality [1-100]; 0: uncompressed."
    )
    rolling_shutter_s: float = Field(
        0.0, ge=0, description="Row readout time from the top row to the bottom row [s]."
    )
    auto_exposure: bool = Field(
        False,
        description=(
            "Auto gain: the gain follows the scene's brightness towards the nominal level "
            "(within 1/4-8 x); brightness is light_level x exposure_s / 0.02 s x gain."
        ),
    )
    light_level: float = Field(
        1.0, gt=0, le=4, description="Illumination of the scene relative to nominal [-]."
    )
    vignetting: float = Field(
        0.0,
        ge=0,
        le=0.9,
        description="Lens fall-off: brightness 1 - vignetting at the image corners [-].",
    )
    lens_thin_prism: ThinPrism = Field(
        (0.0, 0.0, 0.0, 0.0),
        description=(
            "Thin-prism terms (s1, s2, s3, s4) of the true lens [-], which the five-term "
            "calibration model cannot fit."
        ),
    )
    adaptive_threshold: bool = Field(
        False,
        description=(
            "The detector's presence threshold follows the frame's noise and brightness "
            "(false: a fixed 0.35 x the plate's configured contrast)."
        ),
    )
    plate_checks: bool = Field(
        False,
        description=(
            "Check area, shape, contrast, edge cuts and heading continuity, and reject "
            "the frame (valid = 0) when one fails."
        ),
    )
    occluders: tuple[OccluderSpec, ...] = Field(
        (),
        description="Things drawn over the image for a time window ([[sensor.camera.occluders]]).",
    )
    motion_blur: bool = Field(True, description="Average the robot over the exposure.")
    exposure_s: float = Field(
        0.02, gt=0, description="Exposure time, ending at the frame time [s]."
    )
    max_blur_subframes: int = Field(
        8,
        ge=1,
        le=32,
        description="Most sub-poses averaged for motion blur (about one per 0.5 px of motion).",
    )
    fps: float = Field(15.0, gt=0, description="Frame rate [frames/s] (paper: 15 fps).")
    latency_frames: int = Field(
        1, ge=0, le=10, description="A frame's measurement arrives this many frames later."
    )
    floor_texture: float = Field(
        0.5, ge=0, le=1, description="Contrast of the floor's texture and tile seams [0-1]."
    )
    lighting_unevenness: float = Field(
        0.3, ge=0, le=1, description="Strength of vignetting and uneven lighting [0-1]."
    )
    plate_bgr: tuple[int, int, int] = Field(
        (0, 140, 255),
        description="Colour of the rocket plate, (blue, green, red) [0-255]; must be saturated.",
    )
    plate_height_m: float = Field(
        0.055, ge=0, description="Height of the plate above the floor [m] (RP6: 5.5 cm)."
    )
    calibration: str = Field(
        "auto",
        description=(
            '"auto": calibrate at the start of the run from checkerboard views rendered '
            'through this camera (deterministic, cached); "none": uncalibrated (the '
            "nominal pinhole: known mounting position and focal length, no distortion, no "
            "tilt); otherwise a calibration file from `skidsteer calibrate`, relative to "
            "the level file."
        ),
    )
    latency_compensation: bool = Field(
        False, description="Predict the estimate forward over the latency."
    )
    heading_method: Literal["axis", "farthest"] = Field(
        "axis",
        description=(
            '"farthest": heading towards the contour point farthest from the centroid '
            '(the paper); "axis": the plate\'s principal axis, its sign from that point.'
        ),
    )

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("preset") == "webcam":
            return {**WEBCAM, **data}
        return data

    @property
    def webcam_effects(self) -> bool:
        """Whether any effect needs the webcam pipeline (else the ideal, faster one)."""
        return (
            self.temporal_noise
            or self.shot_noise > 0
            or self.jpeg_quality > 0
            or self.auto_exposure
            or self.brightness != 1.0
        )

    @property
    def brightness(self) -> float:
        """Scene brightness before gain: light_level x exposure_s / 0.02 s [-]."""
        return self.light_level * self.exposure_s / NOMINAL_EXPOSURE_S

    @property
    def true_dist_coeffs(self) -> tuple[float, ...]:
        """The true lens in OpenCV's 12-term order (k1, k2, p1, p2, k3, 0, 0, 0, s1-s4)."""
        if not any(self.lens_thin_prism):
            return tuple(self.distortion)
        return (*self.distortion, 0.0, 0.0, 0.0, *self.lens_thin_prism)

    @model_validator(mode="after")
    def _check(self) -> CameraSpec:
        if self.exposure_s > 1.0 / self.fps + 1e-12:
            raise ValueError(
                f"exposure_s ({self.exposure_s}) must not exceed the frame period 1/fps "
                f"({1.0 / self.fps:.4f} s)"
            )
        if any(not 0 <= c <= 255 for c in self.plate_bgr):
            raise ValueError(f"plate_bgr {self.plate_bgr} must lie in 0-255")
        if max(self.plate_bgr) - min(self.plate_bgr) < 100:
            raise ValueError(
                f"plate_bgr {self.plate_bgr} is not saturated enough to threshold "
                "(need max - min >= 100)"
            )
        if self.plate_height_m >= self.height_m:
            raise ValueError("plate_height_m must lie below the camera")
        corner = math.hypot(self.width_px, self.height_px) / (2.0 * self.focal_px)
        k1, k2, _, _, k3 = self.distortion
        r = valid_radius(self.distortion)
        if r * (1.0 + k1 * r**2 + k2 * r**4 + k3 * r**6) < 1.02 * corner:
            raise ValueError(
                f"distortion {self.distortion} folds back inside the image "
                "(the radial polynomial is not monotonic out to the image corners)"
            )
        return self

    @property
    def frame_period_s(self) -> float:
        """Time between frames, 1 / fps [s]."""
        return 1.0 / self.fps

    @property
    def latency_s(self) -> float:
        """Delay from a frame's capture to its measurement [s]."""
        return self.latency_frames / self.fps


def valid_radius(distortion: Distortion) -> float:
    """The normalised radius up to which the radial distortion is monotonic [-].

    Beyond it, r (1 + k1 r^2 + k2 r^4 + k3 r^6) turns back and points far outside the view
    would be drawn inside the image; projections beyond it are treated as not visible.
    """
    k1, k2, _, _, k3 = distortion
    r = np.linspace(0.0, 4.0, 4001)
    r2 = r * r
    slope = 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2**2 + 7.0 * k3 * r2**3
    bad = np.nonzero(slope <= 0.05)[0]
    return float(r[bad[0]]) if bad.size else float(r[-1])


class EkfSpec(BaseModel):
    """The extended Kalman filter that fuses the wheel speeds with the camera (``[sensor.ekf]``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    y_icr_left_m: float | None = Field(
        None, gt=0, description="y_ICRl of the prediction model [m]; unset: identified."
    )
    y_icr_right_m: float | None = Field(
        None, lt=0, description="y_ICRr of the prediction model [m]; unset: identified."
    )
    x_icr_v_m: float | None = Field(
        None, description="x_ICRv of the prediction model [m]; unset: identified."
    )
    speed_noise: float = Field(
        0.03,
        ge=0,
        description="Process noise: standard deviation of u, v per unit of |u| [-].",
    )
    speed_noise_floor_mps: float = Field(
        0.001, ge=0, description="Process noise on u and v at rest [m/s]."
    )
    yaw_noise: float = Field(
        0.05, ge=0, description="Process noise: standard deviation of r per unit of |r| [-]."
    )
    yaw_noise_floor_radps: float = Field(
        0.01, ge=0, description="Process noise on r at rest [rad/s]."
    )
    bias_walk: float = Field(
        0.002,
        ge=0,
        description="Random walk of the yaw-rate bias state [rad/s per square-root second].",
    )
    position_sigma_m: float = Field(
        0.0015, gt=0, description="Camera measurement noise on x and y [m]."
    )
    heading_sigma_rad: float = Field(
        0.03, gt=0, description="Camera measurement noise on the heading [rad]."
    )
    gate: float = Field(
        11.34,
        gt=0,
        description=(
            "Mahalanobis gate: a measurement whose squared distance d^2 = y^T S^-1 y "
            "exceeds it is rejected (chi-square, 3 degrees of freedom, 99 %: 11.34)."
        ),
    )
    reinit_after: int = Field(
        30,
        ge=1,
        description=(
            "Consecutive valid but gated measurements after which the filter restarts "
            "from the camera (it was lost, e.g. the robot was pushed)."
        ),
    )
