"""The camera's specification as a level file states it (no OpenCV needed to read it).

:class:`CameraSpec` is the ``[sensor.camera]`` table of a level: image size, intrinsics,
lens distortion in OpenCV's order, mounting pose, sensor noise, exposure, frame rate,
latency, and the plate the detector looks for. ``sandbox.sensing.vision.camera`` turns it into
OpenCV's camera model.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

Distortion = tuple[float, float, float, float, float]


class CameraSpec(BaseModel):
    """An overhead webcam: optics, mounting, sensor, timing and the plate it looks for."""

    model_config = ConfigDict(frozen=True, extra="forbid")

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
