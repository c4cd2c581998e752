"""The vision sensor's camera frame, shown as an inset in the side panel.

A camera frame is 640 x 480 BGR; converting it to a window surface and scaling it on
every window frame costs more than the rest of the drawing. :class:`CameraView` does it
once per camera frame (the sensor counts them in ``frames_captured``), straight to the
inset's size with OpenCV (halved by averaging, then bilinear: a few times faster than
area averaging at any ratio), then BGR to RGB in one pass, and blits the cached surface
otherwise.
"""

from __future__ import annotations

import cv2
import numpy as np
import pygame
from numpy.typing import NDArray

from sandbox.play.view import PLATE_MARK


def fit_size(image_size: tuple[int, int], box: tuple[int, int]) -> tuple[int, int]:
    """The largest size with the image's aspect that fits in ``box`` [px].

    >>> fit_size((640, 480), (280, 400)), fit_size((640, 480), (1000, 150))
    ((280, 210), (200, 150))
    """
    w, h = image_size
    scale = min(box[0] / w, box[1] / h)
    return (max(1, int(w * scale)), max(1, int(h * scale)))


def bgr_to_surface(image: object, size: tuple[int, int] | None = None) -> pygame.Surface | None:
    """A BGR or grey uint8 image array as an RGB surface, scaled to ``size`` if given.

    Returns:
        The surface, or None when the array is neither a BGR nor a grey image.
    """
    array = np.asarray(image)
    if array.dtype != np.uint8 or array.ndim not in (2, 3):
        return None
    if array.ndim == 3 and array.shape[2] < 3:
        return None
    height, width = array.shape[:2]
    if size is not None and size != (width, height):
        if 2 * size[0] <= width and 2 * size[1] <= height:  # halve by averaging first
            array = cv2.resize(array, (width // 2, height // 2), interpolation=cv2.INTER_AREA)
        array = cv2.resize(array, size, interpolation=cv2.INTER_LINEAR)
    if array.ndim == 2:
        rgb = cv2.cvtColor(array, cv2.COLOR_GRAY2RGB)
    else:
        rgb = cv2.cvtColor(np.ascontiguousarray(array[:, :, :3]), cv2.COLOR_BGR2RGB)
    h, w = rgb.shape[:2]
    return pygame.image.frombuffer(rgb.tobytes(), (w, h), "RGB")


def has_camera(sensor: object) -> bool:
    """Whether ``sensor`` offers camera frames (``last_frame``), without fetching one."""
    return hasattr(type(sensor), "last_frame") or "last_frame" in getattr(sensor, "__dict__", {})


class CameraView:
    """The sensor's camera frame, scaled into a rectangle, converted once per frame.

    A sensor with a camera has ``last_frame`` (an (h, w, 3) BGR or (h, w) grey uint8
    array, or None before the first frame). When it also counts ``frames_captured``, the
    frame is fetched and converted only when that count changes (or the inset's size
    does); otherwise on every draw.
    """

    def __init__(self) -> None:
        self._key: object = object()
        self._surface: pygame.Surface | None = None
        self._scaled: pygame.Surface | None = None
        self._image_size: tuple[int, int] | None = None
        self._last_image: NDArray[np.uint8] = np.zeros((1, 1, 3), np.uint8)
        self.conversions = 0
        """How many camera frames were converted (once per new frame or new size)."""

    @staticmethod
    def to_surface(image: object) -> pygame.Surface | None:
        """A BGR or grey uint8 image array as a surface at its own size (None otherwise)."""
        return bgr_to_surface(image)

    def draw(
        self, surface: pygame.Surface, rect: pygame.Rect, sensor: object, *, force: bool = False
    ) -> pygame.Rect | None:
        """Draw the sensor's frame scaled into ``rect`` (keeping its aspect) when it is new.

        Returns:
            The area drawn, or None when nothing was (no frame yet, or the frame and the
            area are unchanged and not ``force``).
        """
        key = getattr(sensor, "frames_captured", None)
        fresh = key is None or key != self._key
        box = (max(1, rect.width), max(1, rect.height))
        if fresh:
            image = getattr(sensor, "last_frame", None)
            if image is None:
                return None
            array = np.asarray(image)
            if array.ndim < 2:
                return None
            image_size = (array.shape[1], array.shape[0])
            scaled = bgr_to_surface(array, fit_size(image_size, box))
            if scaled is None:
                return None
            self._image_size, self._scaled, self._key = image_size, scaled, key
            self._surface = None  # the full-size frame is made only when asked for
            self._last_image = array
            self.conversions += 1
        elif self._scaled is None or self._image_size is None:
            return None
        else:
            size = fit_size(self._image_size, box)
            if self._scaled.get_size() != size:
                self._scaled = bgr_to_surface(self._last_image, size)
                self.conversions += 1
            elif not force:
                return None
        assert self._scaled is not None
        surface.blit(self._scaled, rect.topleft)
        return pygame.draw.rect(surface, PLATE_MARK, (*rect.topleft, *self._scaled.get_size()), 1)

    @property
    def frame_surface(self) -> pygame.Surface | None:
        """The last camera frame at its own size (None before the first)."""
        if self._surface is None and self._image_size is not None:
            self._surface = bgr_to_surface(self._last_image)
        return self._surface
