"""Write the frames a vision sensor saw: PNGs and ``frames.csv`` (``skidsteer frames``).

:class:`FrameSink` is a :class:`~sandbox.sensing.vision.sensor.VisionSensor` frame
listener: each frame is written as ``frame_00000.png`` (or ``.jpg``) exactly as the detector read it
(noise, blur, rolling shutter, compression, occluders), and ``frames.csv`` gets one row
per frame: its number, file, capture time k / fps, delivery time (capture plus latency),
the true pose at the capture time, the estimate right after the frame was used, and
whether the plate was detected and the measurement valid (used).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import cv2

from sandbox.sensing.vision.sensor import FrameRecord

HEADER = (
    "frame",
    "file",
    "t_capture",
    "t_delivery",
    "x",
    "y",
    "theta",
    "x_est",
    "y_est",
    "theta_est",
    "detected",
    "valid",
)


class FrameSink:
    """Write every frame handed to it into ``out_dir``, with ``frames.csv``.

    Args:
        out_dir: the folder.
        suffix: the image files' type, ``png`` or ``jpg``.
        params: ``cv2.imwrite`` parameters (compression level or quality).
    """

    def __init__(self, out_dir: Path, suffix: str = "png", params: Sequence[int] = ()) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self.out_dir = out_dir
        self.suffix = suffix
        self.params = list(params)
        self.count = 0
        self.bytes_written = 0
        """Size of the image files written so far [bytes]."""
        self._csv = (out_dir / "frames.csv").open("w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._csv)
        self._writer.writerow(HEADER)

    def __call__(self, record: FrameRecord) -> None:
        """Write one frame and its row."""
        name = f"frame_{record.index:05d}.{self.suffix}"
        cv2.imwrite(str(self.out_dir / name), record.image, self.params)
        self.bytes_written += (self.out_dir / name).stat().st_size
        t, e = record.truth, record.estimate
        self._writer.writerow(
            [
                record.index,
                name,
                repr(record.capture_s),
                repr(record.delivery_s),
                repr(t.x),
                repr(t.y),
                repr(t.theta),
                repr(e.x),
                repr(e.y),
                repr(e.theta),
                int(record.detected),
                int(record.valid),
            ]
        )
        self.count += 1

    def close(self) -> None:
        """Close ``frames.csv``."""
        self._csv.close()
