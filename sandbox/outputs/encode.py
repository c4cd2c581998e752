"""Video files from RGB frames: GIF with a palette that keeps the drawing's colours, MP4.

:func:`open_video` picks the encoder from the file name:

- ``.gif``: Pillow, one global palette for the whole file. The palette starts with the
  drawing's own colours (``key_colours``: reference, path, robot, text), exact, and is
  filled up to 256 entries by a median cut of the first frame. Every frame is mapped to
  it without dithering, so the thin coloured lines keep their colour and the frames
  compress well. The file is size-bounded: frames wider than ``GIF_MAX_WIDTH_PX`` are
  scaled down, and when the file would exceed ``max_bytes`` every frame is scaled down
  further until it fits.
- ``.mp4``: H.264 (``libx264``, yuv420p, ``+faststart``: what browsers play) through
  PyAV, the FFmpeg bindings packaged on PyPI. Without a usable H.264 encoder, OpenCV's
  MPEG-4 Part 2 (``mp4v``) is the fallback; :attr:`VideoEncoder.codec` tells which.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any, Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.world.errors import SandboxError

RGB = tuple[int, int, int]
Frame = NDArray[np.uint8]
"""An (h, w, 3) RGB uint8 image."""

VIDEO_SUFFIXES = (".mp4", ".gif")

GIF_MAX_WIDTH_PX = 480
"""GIF frames are scaled down to at most this width [px]."""

GIF_MAX_BYTES = 16 * 2**20
"""Default upper bound of a GIF file's size [bytes]."""

H264_CRF = 23
"""x264 constant rate factor (lower: better and larger) [-]."""


class VideoEncoder(Protocol):
    """Appends RGB frames to a video file."""

    path: Path
    codec: str
    frames: int

    def write(self, rgb: Frame) -> None:
        """Append one (h, w, 3) RGB frame (later frames are fitted to the first's size)."""
        ...

    def close(self) -> None:
        """Finish the file."""
        ...


def _fit(rgb: Frame, size: tuple[int, int]) -> Frame:
    """``rgb`` resized to ``size`` (w, h) when it is not that size."""
    if (rgb.shape[1], rgb.shape[0]) == size:
        return rgb
    return np.asarray(cv2.resize(rgb, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)


class GifEncoder:
    """A GIF with one palette made of the drawing's colours and the first frame's.

    Args:
        path: the file.
        fps: frames per second; GIF delays are whole hundredths of a second, so the
            delay is ``round(100 / fps)`` [1/100 s].
        key_colours: colours the palette keeps exactly (RGB).
        max_bytes: the file's size bound [bytes].
        max_width_px: frames are scaled down to at most this width [px].
    """

    def __init__(
        self,
        path: Path,
        fps: float,
        key_colours: Sequence[RGB] = (),
        *,
        max_bytes: int = GIF_MAX_BYTES,
        max_width_px: int = GIF_MAX_WIDTH_PX,
    ) -> None:
        self.path = path
        self.codec = "gif"
        self.frames = 0
        self.fps = fps
        self.key_colours = [tuple(int(c) for c in k) for k in key_colours][:64]
        self.max_bytes = max_bytes
        self.max_width_px = max_width_px
        self._size: tuple[int, int] | None = None
        self._palette: Any = None
        self._images: list[Any] = []

    def _make_palette(self, rgb: Frame) -> Any:
        from PIL import Image

        keys = list(dict.fromkeys(self.key_colours))
        adaptive = Image.fromarray(rgb).quantize(
            colors=256 - len(keys), method=Image.Quantize.MEDIANCUT
        )
        values = adaptive.getpalette() or []
        colours = [c for k in keys for c in k] + values[: 3 * (256 - len(keys))]
        colours += [0] * (768 - len(colours))
        palette = Image.new("P", (1, 1))
        palette.putpalette(colours)
        return palette

    def write(self, rgb: Frame) -> None:
        """Map one frame to the palette and keep it."""
        from PIL import Image

        if self._size is None:
            h, w = rgb.shape[:2]
            scale = min(1.0, self.max_width_px / w)
            self._size = (max(2, round(w * scale)), max(2, round(h * scale)))
        frame = np.ascontiguousarray(_fit(rgb, self._size))
        if self._palette is None:
            self._palette = self._make_palette(frame)
        image = Image.fromarray(frame).quantize(palette=self._palette, dither=Image.Dither.NONE)
        self._images.append(image)
        self.frames += 1

    def _encode(self, images: list[Any]) -> bytes:
        buffer = io.BytesIO()
        images[0].save(
            buffer,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=max(2, round(100.0 / self.fps)) * 10,
            loop=0,
            optimize=False,
            disposal=1,
        )
        return buffer.getvalue()

    def close(self) -> None:
        """Write the file, scaled down until it fits ``max_bytes``."""
        from PIL import Image

        if not self._images:
            return
        images = self._images
        data = self._encode(images)
        for _ in range(4):
            if len(data) <= self.max_bytes:
                break
            factor = 0.92 * math.sqrt(self.max_bytes / len(data))
            w, h = images[0].size
            size = (max(2, round(w * factor)), max(2, round(h * factor)))
            images = [im.resize(size, Image.Resampling.NEAREST) for im in images]
            data = self._encode(images)
        self.path.write_bytes(data)
        self._images = []


class H264Encoder:
    """H.264 in MP4 through PyAV (``libx264``, yuv420p, ``+faststart``).

    Raises:
        ImportError, ValueError: PyAV or its H.264 encoder is not available.
    """

    def __init__(self, path: Path, fps: float) -> None:
        import av

        if "libx264" not in av.codecs_available:
            raise ValueError("PyAV has no libx264 encoder")
        self.path = path
        self.codec = "h264"
        self.frames = 0
        self._rate = Fraction(fps).limit_denominator(1000)
        self._av = av
        self._container: Any = None
        self._stream: Any = None
        self._size: tuple[int, int] | None = None

    def _open(self, width: int, height: int) -> None:
        av = self._av
        self._size = (width - width % 2, height - height % 2)  # yuv420p: even sizes
        self._container = av.open(str(self.path), mode="w", options={"movflags": "+faststart"})
        stream = self._container.add_stream("libx264", rate=self._rate)
        stream.width, stream.height = self._size
        stream.pix_fmt = "yuv420p"
        stream.options = {"crf": str(H264_CRF), "preset": "veryfast"}
        self._stream = stream

    def write(self, rgb: Frame) -> None:
        """Encode one frame."""
        if self._size is None:
            self._open(rgb.shape[1], rgb.shape[0])
        assert self._size is not None
        w, h = self._size
        frame = rgb[:h, :w] if rgb.shape[0] >= h and rgb.shape[1] >= w else _fit(rgb, (w, h))
        video_frame = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(frame), format="rgb24")
        for packet in self._stream.encode(video_frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        """Flush the encoder and close the file."""
        if self._container is None:
            return
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()
        self._container = None


class Mp4vEncoder:
    """MPEG-4 Part 2 in MP4 through OpenCV (the fallback: most browsers do not play it)."""

    def __init__(self, path: Path, fps: float) -> None:
        self.path = path
        self.codec = "mp4v"
        self.frames = 0
        self.fps = fps
        self._writer: Any = None
        self._size: tuple[int, int] | None = None

    def write(self, rgb: Frame) -> None:
        """Encode one frame."""
        if self._size is None:
            self._size = (rgb.shape[1], rgb.shape[0])
            fourcc = cv2.VideoWriter.fourcc(*"mp4v")
            self._writer = cv2.VideoWriter(str(self.path), fourcc, self.fps, self._size)
            if not self._writer.isOpened():
                raise SandboxError(f"--video {self.path}: OpenCV cannot write MP4 here")
        bgr = cv2.cvtColor(np.ascontiguousarray(_fit(rgb, self._size)), cv2.COLOR_RGB2BGR)
        self._writer.write(bgr)
        self.frames += 1

    def close(self) -> None:
        """Close the file."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None


def check_video_path(path: Path) -> None:
    """Raise ``SandboxError`` unless ``path`` names a .mp4 or .gif file."""
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise SandboxError(f"--video {path}: expected a .mp4 or .gif file name")


def open_video(
    path: Path, fps: float, key_colours: Sequence[RGB] = (), *, max_gif_bytes: int = GIF_MAX_BYTES
) -> VideoEncoder:
    """An encoder for ``path`` (``.gif`` or ``.mp4``: H.264, else ``mp4v``).

    Args:
        path: the video file; its folder is created.
        fps: frames per second of the video [1/s].
        key_colours: for a GIF, the colours its palette keeps exactly (RGB).
        max_gif_bytes: for a GIF, its size bound [bytes].

    Raises:
        SandboxError: the suffix is neither ``.mp4`` nor ``.gif``.
    """
    check_video_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        return GifEncoder(path, fps, key_colours, max_bytes=max_gif_bytes)
    try:
        return H264Encoder(path, fps)
    except (ImportError, ValueError):
        return Mp4vEncoder(path, fps)
