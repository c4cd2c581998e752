"""The webcam's sensor and encoder: gain, shot and read noise, JPEG, applied where a frame is read.

The renderer draws a *clean* frame: the scene at its nominal brightness, lit unevenly
with vignetting, blurred by the optics, the robot drawn at its rolling-shutter poses.
The sensor then makes the delivered frame, pixel by pixel:

    I = clip(b g c + n sqrt((sigma_r g)^2 + k_s g b g c), 0, 255)

with c the clean value, b = light_level x exposure_s / 0.02 s the scene's brightness, g
the auto gain, sigma_r the read noise (``noise_sigma``), k_s the shot-noise coefficient
(``shot_noise``) and n unit Gaussian noise, fresh every frame over the whole frame; then
the frame is JPEG-compressed at ``jpeg_quality`` and decoded, as an MJPEG webcam's driver
delivers it.

Every step is local (per pixel, or per 16 x 16 JPEG block with 4:2:0 chroma), and the
noise at a pixel is a function of the frame's random offset and the pixel's position. So a
region of the frame can be made alone: :class:`SensorFrame` makes the regions that are
read (the detector's window, grown by the 2 px that the decoder's chroma interpolation
reaches and then to whole JPEG blocks) and the whole frame only when it is asked for
(a full search, the frames command). A region made alone has the same pixels as the same
region of the whole frame.

The auto gain (:class:`AutoGain`) follows the frame's mean level towards the nominal
scene's: g <- g (m_nominal / m)^0.5 per frame, within [1/4, 8].
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.spec import CameraSpec

Image = NDArray[np.uint8]
Box = tuple[int, int, int, int]

JPEG_BLOCK = 16
"""A JPEG minimum coded unit with 4:2:0 chroma subsampling [px]."""
JPEG_MARGIN = 2
"""Pixels beyond a region that the decoder's chroma upsampling reads (one chroma sample) [px]."""
BANK_MARGIN = 64
"""Extra rows and columns of the noise bank, the range of the per-frame offsets [px]."""
GAIN_RANGE = (0.25, 8.0)
"""The auto gain's limits [-]."""


class AutoGain:
    """Auto exposure as a webcam does it with a fixed exposure: the analogue gain.

    Args:
        spec: the camera (brightness, whether the gain is automatic).
        nominal_mean: the mean grey level of the clean scene at brightness 1 [0-255].
    """

    def __init__(self, spec: CameraSpec, nominal_mean: float) -> None:
        self.enabled = spec.auto_exposure
        self.brightness = spec.brightness
        self.nominal_mean = max(nominal_mean, 1.0)
        self.gain = 1.0

    def reset(self) -> None:
        """Start from gain 1 (the first frames are then too dark or too bright)."""
        self.gain = 1.0

    def update(self, clean_mean: float) -> float:
        """One frame: the gain used for it, then adapted towards the nominal level."""
        used = self.gain
        if self.enabled:
            level = max(clean_mean * self.brightness * used, 0.5)
            ratio = math.sqrt(self.nominal_mean / level)
            self.gain = min(max(used * ratio, GAIN_RANGE[0]), GAIN_RANGE[1])
        return used


class SensorNoise:
    """Unit Gaussian noise over a bank larger than the frame, cut at a per-frame offset.

    Args:
        height: frame rows [px].
        width: frame columns [px].
        rng: the random stream (the bank and every offset).
    """

    def __init__(self, height: int, width: int, rng: np.random.Generator) -> None:
        shape = (height + BANK_MARGIN, width + BANK_MARGIN, 3)
        self.bank = rng.standard_normal(shape, dtype=np.float32)
        self.rng = rng

    def offset(self) -> tuple[int, int]:
        """A fresh (row, column) offset for the next frame."""
        oy, ox = self.rng.integers(0, BANK_MARGIN + 1, size=2)
        return int(oy), int(ox)


class SensorFrame:
    """A delivered frame, made region by region on demand (module docstring).

    Args:
        clean: the clean frame (H, W, 3) uint8; read until the next frame is rendered.
        spec: the camera.
        noise: the noise bank.
        offset: this frame's noise offset (row, column).
        level: b g, the scene's brightness times the gain of this frame [-].
        gain: g, the gain of this frame (it scales the noise) [-].
    """

    def __init__(
        self,
        clean: Image,
        spec: CameraSpec,
        noise: SensorNoise,
        offset: tuple[int, int],
        level: float,
        gain: float,
    ) -> None:
        self.clean = clean
        self.shape = clean.shape
        self._spec = spec
        self._noise = noise
        self._offset = offset
        self._level = level
        self._read_var = (spec.noise_sigma * gain) ** 2
        self._shot = spec.shot_noise * gain
        self._made: list[tuple[Box, Image]] = []
        self._full: Image | None = None

    def full(self) -> Image:
        """The whole frame (H, W, 3) uint8 (made once, then kept)."""
        if self._full is None:
            h, w = self.shape[:2]
            self._full = self._make((0, 0, w, h))
        return self._full

    def region(self, x0: int, y0: int, x1: int, y1: int) -> Image:
        """frame[y0:y1, x0:x1] (read-only view)."""
        if self._full is not None:
            return self._full[y0:y1, x0:x1]
        for (bx0, by0, bx1, by1), pixels in self._made:
            if bx0 <= x0 and by0 <= y0 and x1 <= bx1 and y1 <= by1:
                return pixels[y0 - by0 : y1 - by0, x0 - bx0 : x1 - bx0]
        h, w = self.shape[:2]
        if self._spec.jpeg_quality > 0:
            m, b = JPEG_MARGIN, JPEG_BLOCK
            box = (
                max((x0 - m) // b * b, 0),
                max((y0 - m) // b * b, 0),
                min(-(-(x1 + m) // b) * b, w),
                min(-(-(y1 + m) // b) * b, h),
            )
        else:
            box = (x0, y0, x1, y1)
        pixels = self._make(box)
        self._made.append((box, pixels))
        return pixels[y0 - box[1] : y1 - box[1], x0 - box[0] : x1 - box[0]]

    def _make(self, box: Box) -> Image:
        x0, y0, x1, y1 = box
        signal = self.clean[y0:y1, x0:x1].astype(np.float32)
        oy, ox = self._offset
        n = self._noise.bank[oy + y0 : oy + y1, ox + x0 : ox + x1]
        level = self._level
        if self._shot > 0 or self._read_var > 0:
            variance = cv2.addWeighted(signal, self._shot * level, signal, 0.0, self._read_var)
            noise = cv2.multiply(n, cv2.sqrt(variance))
            out = cv2.addWeighted(signal, level, noise, 1.0, 0.0, dtype=cv2.CV_8U)
        else:
            out = cv2.addWeighted(signal, level, signal, 0.0, 0.0, dtype=cv2.CV_8U)
        q = self._spec.jpeg_quality
        if q > 0:
            ok, data = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, q])
            decoded = cv2.imdecode(data, cv2.IMREAD_COLOR) if ok else None
            if decoded is not None:
                out = decoded
        result: Image = np.asarray(out, dtype=np.uint8)
        result.flags.writeable = False
        return result


def frame_pixels(frame: Image | SensorFrame, x0: int, y0: int, x1: int, y1: int) -> Image:
    """frame[y0:y1, x0:x1] of an image or a :class:`SensorFrame`."""
    if isinstance(frame, SensorFrame):
        return frame.region(x0, y0, x1, y1)
    return frame[y0:y1, x0:x1]


def full_frame(frame: Image | SensorFrame) -> Image:
    """The whole frame of an image or a :class:`SensorFrame`."""
    return frame.full() if isinstance(frame, SensorFrame) else frame


def vignetting_gain(height: int, width: int, strength: float) -> NDArray[np.float32]:
    """Lens fall-off (H, W): 1 at the centre, 1 - strength at the corners, cos^4-like."""
    u = np.linspace(-1.0, 1.0, width, dtype=np.float32)[None, :]
    v = np.linspace(-1.0, 1.0, height, dtype=np.float32)[:, None] * (height / width)
    r2 = (u * u + v * v) / (1.0 + (height / width) ** 2)
    # cos^4 of a field angle whose value at the corner gives 1 - strength.
    c4_corner = 1.0 - strength
    tan2 = (c4_corner**-0.5 - 1.0) * r2
    result: NDArray[np.float32] = (1.0 / (1.0 + tan2) ** 2).astype(np.float32)
    return result
