"""The overhead-camera pose sensor: rendering, detection, calibration (paper section V).

- ``camera``: :class:`CameraSpec` and OpenCV's camera model.
- ``render``: headless synthetic frames (numpy + OpenCV, no window).
- ``detect``: the plate's centroid and heading, mapped to arena metres.
- ``calibration``: checkerboard calibration and its JSON file.
- ``sensor``: :class:`VisionSensor`, a ``sandbox.sensors.PoseSensor``.

Importing this package does not import pygame.
"""

from __future__ import annotations

from sandbox.vision.calibration import BoardSpec, Calibration, CalibrationError, calibrate
from sandbox.vision.camera import Camera, CameraModel, CameraSpec
from sandbox.vision.detect import Detection, HeadingUnwrapper, PlateDetector, annotate
from sandbox.vision.render import FrameRenderer, render_frame, rocket_plate
from sandbox.vision.sensor import ConstantVelocityCompensator, LatencyCompensator, VisionSensor

__all__ = [
    "BoardSpec",
    "Calibration",
    "CalibrationError",
    "Camera",
    "CameraModel",
    "CameraSpec",
    "ConstantVelocityCompensator",
    "Detection",
    "FrameRenderer",
    "HeadingUnwrapper",
    "LatencyCompensator",
    "PlateDetector",
    "VisionSensor",
    "annotate",
    "calibrate",
    "render_frame",
    "rocket_plate",
]
