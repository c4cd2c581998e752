"""Recording what the play window shows as a video (``skidsteer play --video FILE``).

:class:`WindowRecorder` grabs the window's pixels at the video's frame rate in real time
(the frame clock's intervals, so the video plays at the speed the player saw; paused and
countdown time included) and hands them to the encoders of :mod:`sandbox.outputs.encode`:
an MP4 in H.264 at ``MP4_FPS``, or a GIF at ``GIF_FPS`` whose palette keeps the scene's
colours. The video keeps the first frame's size; later frames (a resized window) are
scaled to it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygame

from sandbox.outputs.encode import RGB, VideoEncoder, open_video
from sandbox.play import view

MP4_FPS = 30
"""Frame rate of a window MP4 [1/s]."""

GIF_FPS = 10
"""Frame rate of a window GIF [1/s]."""

KEY_COLOURS: tuple[RGB, ...] = (
    view.FLOOR, view.REFERENCE, view.REFERENCE_POINT, view.TRAIL, view.CHASSIS, view.TRACK,
    view.PLATE, view.PLATE_MARK, view.ESTIMATE, view.ERROR_LINE, view.BACKGROUND,
    view.GRID_MAJOR, view.GRID_MINOR, view.WALL, view.GHOST, view.START,
    (225, 227, 232), (38, 41, 47), (110, 210, 120), (245, 190, 70), (240, 100, 90),
)
"""Colours a window GIF's palette keeps exactly: the scene's and the panel's."""


class WindowRecorder:
    """Grabs the window at a fixed frame rate of real time and encodes it.

    Args:
        path: the video file (``.mp4`` or ``.gif``).
        fps: frames per second (None: ``MP4_FPS`` or ``GIF_FPS`` by the suffix).
    """

    def __init__(self, path: Path, fps: float | None = None) -> None:
        gif = path.suffix.lower() == ".gif"
        self.fps = fps if fps is not None else float(GIF_FPS if gif else MP4_FPS)
        self.encoder: VideoEncoder = open_video(path, self.fps, KEY_COLOURS)
        self.path = path
        self._due = 0.0  # real time until the next frame is grabbed [s]

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return self.encoder.frames

    def frame(self, surface: pygame.Surface, elapsed_s: float) -> bool:
        """Grab ``surface`` when a video frame is due after ``elapsed_s`` more real time.

        Returns:
            Whether a frame was grabbed.
        """
        period = 1.0 / self.fps
        if self.encoder.frames:  # the first frame is the video's t = 0
            self._due -= max(elapsed_s, 0.0)
            if self._due > 1e-9:
                return False
            self._due = max(self._due, -period) + period  # no bursts after a stall
        else:
            self._due = period
        pixels = pygame.surfarray.pixels3d(surface)
        rgb = np.ascontiguousarray(pixels.swapaxes(0, 1))
        del pixels  # unlocks the surface
        self.encoder.write(rgb)
        return True

    def close(self) -> None:
        """Finish the file."""
        self.encoder.close()
