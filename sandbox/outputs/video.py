"""The overhead camera's view of a run: PNG frames with their true poses, and videos.

:class:`CameraRecorder` renders the level's camera (``[sensor.camera]``) at its frame
rate while a run goes on, with its own random stream, so recording never changes the
run. ``skidsteer frames`` writes each frame as a PNG (or a JPEG) and the true pose at each
frame time to ``frames.csv`` (for people developing their own vision code); ``skidsteer
run --video FILE.mp4|.gif`` writes the frames as a video with the reference, the path so
far and the sensor's estimate drawn on top (encoders: :mod:`sandbox.outputs.encode`; MP4
at the camera's rate, GIF at ``GIF_FPS``, both in real time).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.outputs.encode import (
    GIF_MAX_WIDTH_PX,
    VIDEO_SUFFIXES,
    VideoEncoder,
    check_video_path,
    open_video,
)
from sandbox.sensing.vision.camera import Camera
from sandbox.sensing.vision.render import FrameRenderer, Image
from sandbox.sim.simulation import Simulation
from sandbox.world.errors import SandboxError
from sandbox.world.trajectories import sample_path
from sandbox.world.types import Pose

FrameSink = Callable[[int, float, Pose, Image], None]
"""Receives (frame index, time [s], true pose, BGR frame) for every captured frame."""

__all__ = ["VIDEO_SUFFIXES", "CameraRecorder", "FrameFiles", "FrameFormat", "VideoWriter"]

GIF_FPS = 10
"""A GIF's frame rate [1/s]: the camera frame due at each tenth of a second."""

# the overlay's colours (BGR, as OpenCV draws them), kept exactly by a GIF's palette
REFERENCE_BGR = (200, 120, 40)
TRAIL_BGR = (40, 40, 220)
ESTIMATE_BGR = (0, 200, 255)
TEXT_BGR = (20, 20, 20)
TEXT_EDGE_BGR = (255, 255, 255)


class CameraRecorder:
    """Renders a level's camera at its frame rate during a run.

    Frame k is taken at the first control step at or after k / fps, and carries that
    step's time and true pose (the simulation only stops at control steps).

    Args:
        sim: the simulation to watch.
        seed: the renderer's own seed (textures, noise): independent of the run's streams.

    Attributes:
        sinks: called with every frame (see :data:`FrameSink`); each may have a ``close``.
    """

    def __init__(self, sim: Simulation, seed: int = 0) -> None:
        self.sim = sim
        self.sinks: list[FrameSink] = []
        spec = sim.level.sensor.camera
        self.camera = Camera(spec, sim.level.arena)
        self.renderer = FrameRenderer(sim.level, self.camera, np.random.default_rng(seed))
        self.period_s = 1.0 / spec.fps
        self.frames = 0

    def capture(self) -> None:
        """Render every frame whose time has come (call after each control step)."""
        while self.frames * self.period_s <= self.sim.time + 1e-9:
            state = self.sim.state
            frame = self.renderer.render(state.pose, self.sim.backend.rock_poses())
            for sink in self.sinks:
                sink(self.frames, self.sim.time, state.pose, frame)
            self.frames += 1

    def close(self) -> None:
        """Close every sink that has a ``close``."""
        for sink in self.sinks:
            close = getattr(sink, "close", None)
            if close is not None:
                close()

    def project(self, xy: NDArray[np.float64], z_m: float = 0.0) -> NDArray[np.int32]:
        """Arena points (N, 2) [m] to integer pixels (N, 2); points out of view dropped."""
        points = np.column_stack([xy, np.full(len(xy), z_m)])
        visible = self.camera.model.visible(points)
        return np.round(self.camera.model.project(points[visible])).astype(np.int32)


@dataclass(frozen=True)
class FrameFormat:
    """How ``skidsteer frames`` writes each frame.

    Attributes:
        kind: ``png`` (lossless) or ``jpg``.
        png_level: PNG compression level, 0 (fastest, largest) to 9 (smallest) [-].
        jpeg_quality: JPEG quality, 1 to 100 [-].
    """

    kind: Literal["png", "jpg"] = "png"
    png_level: int = 3
    jpeg_quality: int = 90

    def __post_init__(self) -> None:
        if not 0 <= self.png_level <= 9:
            raise SandboxError(f"--png-level must be 0 to 9 (got {self.png_level})")
        if not 1 <= self.jpeg_quality <= 100:
            raise SandboxError(f"--jpeg-quality must be 1 to 100 (got {self.jpeg_quality})")

    def imwrite_params(self) -> list[int]:
        """The ``cv2.imwrite`` parameters."""
        if self.kind == "jpg":
            return [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality]
        return [cv2.IMWRITE_PNG_COMPRESSION, self.png_level]


class FrameFiles:
    """A frame sink that writes ``frame_00000.png`` (or ``.jpg``) ... and ``frames.csv``.

    Attributes:
        bytes_written: the size of the frame files written so far [bytes].
    """

    def __init__(self, out_dir: Path, fmt: FrameFormat | None = None) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self.out_dir = out_dir
        self.format = fmt if fmt is not None else FrameFormat()
        self._params = self.format.imwrite_params()
        self.bytes_written = 0
        self._csv = (out_dir / "frames.csv").open("w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._csv)
        self._writer.writerow(["frame", "file", "t", "x", "y", "theta"])

    def __call__(self, index: int, t: float, pose: Pose, frame: Image) -> None:
        """Write one frame and its row."""
        name = f"frame_{index:05d}.{self.format.kind}"
        ok, data = cv2.imencode(f".{self.format.kind}", frame, self._params)
        if not ok:  # pragma: no cover - OpenCV encodes any BGR uint8 image
            raise SandboxError(f"cannot encode frame {index} as {self.format.kind}")
        (self.out_dir / name).write_bytes(data.tobytes())
        self.bytes_written += int(data.size)
        self._writer.writerow([index, name, repr(t), repr(pose.x), repr(pose.y), repr(pose.theta)])

    def close(self) -> None:
        """Close the CSV file."""
        self._csv.close()


PngFrames = FrameFiles
"""The former name of :class:`FrameFiles`."""


class VideoWriter:
    """A frame sink that draws the run on each frame and writes an MP4 or a GIF.

    The MP4 keeps every camera frame (at the camera's rate); the GIF keeps the frame due
    at each 1 / ``GIF_FPS`` s, so both play in real time.

    Args:
        path: the video file (``.mp4`` or ``.gif``).
        sim: the simulation (reference path, the sensor's estimate, errors).
        fps: the camera's frame rate [1/s].
        project: maps arena points to pixels (``CameraRecorder.project``).
    """

    def __init__(
        self,
        path: Path,
        sim: Simulation,
        fps: float,
        project: Callable[[NDArray[np.float64]], NDArray[np.int32]],
    ) -> None:
        check_video_path(path)
        self.path = path
        self.sim = sim
        self.fps = fps
        self.gif = path.suffix.lower() == ".gif"
        width = sim.level.sensor.camera.width_px
        self.scale = min(1.0, GIF_MAX_WIDTH_PX / width) if self.gif else 1.0
        """A GIF's frames are scaled down first and drawn on after, so lines stay sharp."""
        self.project = project
        self._reference = self._pixels(sample_path(sim.trajectory, sim.duration_s, 600))
        self._trail: list[tuple[float, float]] = []
        video_fps = min(float(GIF_FPS), fps) if self.gif else fps
        keys = [REFERENCE_BGR, TRAIL_BGR, ESTIMATE_BGR, TEXT_BGR, TEXT_EDGE_BGR]
        self.encoder: VideoEncoder = open_video(path, video_fps, [(b[2], b[1], b[0]) for b in keys])
        self._video_fps = video_fps

    def _pixels(self, xy: NDArray[np.float64]) -> NDArray[np.int32]:
        """Arena points [m] to pixels of the video's frames."""
        return np.round(self.project(xy) * self.scale).astype(np.int32)

    def _due(self, index: int) -> bool:
        """Whether camera frame ``index`` goes into the video."""
        if not self.gif:
            return True
        ratio = self._video_fps / self.fps
        return index == 0 or math.floor(index * ratio + 1e-9) != math.floor(
            (index - 1) * ratio + 1e-9
        )

    def __call__(self, index: int, t: float, pose: Pose, frame: Image) -> None:
        """Draw the overlay on a copy of ``frame`` and append it to the video."""
        self._trail.append((pose.x, pose.y))
        if not self._due(index):
            return
        if self.scale < 1.0:
            size = (round(frame.shape[1] * self.scale), round(frame.shape[0] * self.scale))
            image = cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
        else:
            image = frame.copy()
        cv2.polylines(
            image, [self._reference.reshape(-1, 1, 2)], False, REFERENCE_BGR, 3, cv2.LINE_AA
        )
        if len(self._trail) > 1:
            trail = self._pixels(np.array(self._trail))
            cv2.polylines(image, [trail.reshape(-1, 1, 2)], False, TRAIL_BGR, 2, cv2.LINE_AA)
        obs = self.sim.observation
        if self.sim.level.sensor.kind == "vision":
            est = self._pixels(np.array([[obs.pose.x, obs.pose.y]]))
            for u, v in est:
                cv2.drawMarker(image, (int(u), int(v)), ESTIMATE_BGR, cv2.MARKER_CROSS, 12, 2)
        ref = obs.reference
        error = math.hypot(pose.x - ref.x, pose.y - ref.y)
        text = f"t {t:6.2f} s   error {100 * error:5.2f} cm"
        (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
        cv2.rectangle(image, (4, 4), (12 + w, 12 + h + base), TEXT_BGR, cv2.FILLED)
        cv2.putText(
            image, text, (8, 8 + h), cv2.FONT_HERSHEY_SIMPLEX, 0.5, TEXT_EDGE_BGR, 1, cv2.LINE_AA
        )
        self.encoder.write(np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2RGB), dtype=np.uint8))

    def close(self) -> None:
        """Finish the file."""
        self.encoder.close()


def camera_recorder(
    sim: Simulation,
    video: Path | None = None,
    frames_dir: Path | None = None,
    frame_format: FrameFormat | None = None,
) -> CameraRecorder:
    """A recorder of ``sim`` that writes a video, frame files (PNG or JPEG), or both."""
    recorder = CameraRecorder(sim, seed=sim.seed)
    if frames_dir is not None:
        recorder.sinks.append(FrameFiles(frames_dir, frame_format))
    if video is not None:
        recorder.sinks.append(
            VideoWriter(video, sim, sim.level.sensor.camera.fps, recorder.project)
        )
    return recorder
