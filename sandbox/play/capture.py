"""Recording what the play window shows as a video (``skidsteer play --video FILE``).

:class:`WindowRecorder` grabs the window's pixels at the video's frame rate in real time
(the frame clock's intervals, so the video plays at the speed the player saw; paused and
countdown time included) and hands them to the encoders of :mod:`sandbox.outputs.encode`:
an MP4 in H.264 at ``MP4_FPS``, or a GIF at ``GIF_FPS`` whose palette keeps the scene's
colours. The video keeps the first frame's size; later frames (a resized window) are
scaled to it. When the window runs slower than the video's rate, a grabbed frame is
repeated for the periods it stood for, so the video still plays in real time. Encoding
runs in a worker thread (the encoders spend their time in C), so the window waits only
for the copy of its pixels.
"""

from __future__ import annotations

import queue
import threading
from pathlib import Path

import numpy as np
import pygame

from sandbox.outputs.encode import RGB, VideoEncoder, open_video
from sandbox.play import view

MAX_REPEAT = 15
"""A frame stands for at most this many video periods (a longer stall is cut short)."""

MP4_FPS = 30
"""Frame rate of a window MP4 [1/s]."""

GIF_FPS = 10
"""Frame rate of a window GIF [1/s]."""

KEY_COLOURS: tuple[RGB, ...] = (
    view.FLOOR,
    view.REFERENCE,
    view.REFERENCE_POINT,
    view.TRAIL,
    view.CHASSIS,
    view.TRACK,
    view.PLATE,
    view.PLATE_MARK,
    view.ESTIMATE,
    view.ERROR_LINE,
    view.BACKGROUND,
    view.GRID_MAJOR,
    view.GRID_MINOR,
    view.WALL,
    view.GHOST,
    view.START,
    (225, 227, 232),
    (38, 41, 47),
    (110, 210, 120),
    (245, 190, 70),
    (240, 100, 90),
)
"""Colours a window GIF's palette keeps exactly: the scene's and the panel's."""


class _Worker:
    """Feeds frames to an encoder from a thread; ``close`` finishes the file."""

    def __init__(self, encoder: VideoEncoder) -> None:
        self.encoder = encoder
        self.queued = 0
        self._queue: queue.Queue[tuple[np.ndarray, int] | None] = queue.Queue(maxsize=8)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="video encoder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            if self._error is None:
                try:
                    for _ in range(item[1]):
                        self.encoder.write(item[0])
                except BaseException as exc:  # reported by close
                    self._error = exc

    def put(self, rgb: np.ndarray, repeat: int) -> None:
        self._queue.put((rgb, repeat))
        self.queued += repeat

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join()
        self.encoder.close()
        if self._error is not None:
            raise self._error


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
        self._worker = _Worker(self.encoder)
        self._due = 0.0  # real time until the next frame is grabbed [s]

    @property
    def frames(self) -> int:
        """Video frames grabbed so far (repeats included)."""
        return self._worker.queued

    def frame(self, surface: pygame.Surface, elapsed_s: float) -> bool:
        """Grab ``surface`` when a video frame is due after ``elapsed_s`` more real time.

        Returns:
            Whether a frame was grabbed.
        """
        period = 1.0 / self.fps
        repeat = 1
        if self._worker.queued:  # the first frame is the video's t = 0
            self._due -= max(elapsed_s, 0.0)
            if self._due > 1e-9:
                return False
            behind = int(-self._due / period + 1e-9)  # further periods this frame covers
            repeat = 1 + min(behind, MAX_REPEAT - 1)
            self._due += (behind + 1) * period
        else:
            self._due = period
        pixels = pygame.surfarray.pixels3d(surface)
        rgb = np.ascontiguousarray(pixels.swapaxes(0, 1))
        del pixels  # unlocks the surface
        self._worker.put(rgb, repeat)
        return True

    def close(self) -> None:
        """Finish the file (waits for the encoder)."""
        self._worker.close()
