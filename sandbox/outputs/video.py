"""The overhead camera's view of a run: PNG frames with their true poses, and videos.

:class:`CameraRecorder` renders the level's camera (``[sensor.camera]``) at its frame
rate while a run goes on, with its own random stream, so recording never changes the
run. ``skidsteer frames`` writes each frame as a PNG and the true pose at each frame time
to ``frames.csv`` (for people developing their own vision code); ``skidsteer run
--video FILE.mp4|.gif`` writes the frames as a video with the reference, the path so far
and the sensor's estimate drawn on top. MP4 goes through OpenCV's ``VideoWriter``
(``mp4v``), GIF through Pillow.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.camera import Camera
from sandbox.sensing.vision.render import FrameRenderer, Image
from sandbox.sim.simulation import Simulation
from sandbox.world.errors import SandboxError
from sandbox.world.trajectories import sample_path
from sandbox.world.types import Pose

FrameSink = Callable[[int, float, Pose, Image], None]
"""Receives (frame index, time [s], true pose, BGR frame) for every captured frame."""

VIDEO_SUFFIXES = (".mp4", ".gif")
GIF_EVERY = 3
"""A GIF keeps every third camera frame (5 frames/s at 15 fps), shown in real time."""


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


class PngFrames:
    """A frame sink that writes ``frame_00000.png`` ... and ``frames.csv`` into a folder."""

    def __init__(self, out_dir: Path) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self.out_dir = out_dir
        self._csv = (out_dir / "frames.csv").open("w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._csv)
        self._writer.writerow(["frame", "file", "t", "x", "y", "theta"])

    def __call__(self, index: int, t: float, pose: Pose, frame: Image) -> None:
        """Write one frame and its row."""
        name = f"frame_{index:05d}.png"
        cv2.imwrite(str(self.out_dir / name), frame)
        self._writer.writerow([index, name, repr(t), repr(pose.x), repr(pose.y),
                               repr(pose.theta)])

    def close(self) -> None:
        """Close the CSV file."""
        self._csv.close()


class VideoWriter:
    """A frame sink that draws the run on each frame and writes an MP4 or a GIF.

    Args:
        path: the video file (``.mp4`` or ``.gif``).
        recorder_project: maps arena points to pixels (``CameraRecorder.project``).
        sim: the simulation (reference path, the sensor's estimate, errors).
        fps: frames per second of the video (the camera's rate: real time).
    """

    def __init__(self, path: Path, sim: Simulation, fps: float,
                 project: Callable[[NDArray[np.float64]], NDArray[np.int32]]) -> None:
        if path.suffix.lower() not in VIDEO_SUFFIXES:
            raise SandboxError(f"--video {path}: expected a .mp4 or .gif file name")
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.sim = sim
        self.fps = fps
        self.project = project
        self._reference = project(sample_path(sim.trajectory, sim.duration_s, 600))
        self._trail: list[tuple[float, float]] = []
        self._writer: Any = None
        self._gif: list[Any] = []

    def __call__(self, index: int, t: float, pose: Pose, frame: Image) -> None:
        """Draw the overlay on a copy of ``frame`` and append it to the video."""
        image = frame.copy()
        cv2.polylines(image, [self._reference.reshape(-1, 1, 2)], False, (200, 120, 40), 1,
                      cv2.LINE_AA)
        self._trail.append((pose.x, pose.y))
        if len(self._trail) > 1:
            trail = self.project(np.array(self._trail))
            cv2.polylines(image, [trail.reshape(-1, 1, 2)], False, (40, 40, 220), 1, cv2.LINE_AA)
        obs = self.sim.observation
        if self.sim.level.sensor.kind == "vision":
            est = self.project(np.array([[obs.pose.x, obs.pose.y]]))
            for u, v in est:
                cv2.drawMarker(image, (int(u), int(v)), (0, 200, 255), cv2.MARKER_CROSS, 12, 1)
        ref = obs.reference
        error = math.hypot(pose.x - ref.x, pose.y - ref.y)
        text = f"t {t:6.2f} s   error {100 * error:5.2f} cm"
        cv2.putText(image, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 2,
                    cv2.LINE_AA)
        cv2.putText(image, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1,
                    cv2.LINE_AA)
        if self.path.suffix.lower() == ".mp4":
            if self._writer is None:
                height, width = image.shape[:2]
                fourcc = cv2.VideoWriter.fourcc(*"mp4v")
                self._writer = cv2.VideoWriter(str(self.path), fourcc, self.fps, (width, height))
                if not self._writer.isOpened():
                    raise SandboxError(f"--video {self.path}: OpenCV cannot write MP4 here")
            self._writer.write(image)
        else:
            from PIL import Image as PilImage

            small = cv2.resize(image, (image.shape[1] // 2, image.shape[0] // 2),
                               interpolation=cv2.INTER_AREA)
            if index % GIF_EVERY == 0:  # a third of the frames, half the size: GIFs grow fast
                rgb = PilImage.fromarray(np.ascontiguousarray(small[:, :, ::-1]))
                self._gif.append(rgb.quantize(colors=64, method=PilImage.Quantize.MEDIANCUT))

    def close(self) -> None:
        """Finish the file."""
        if self._writer is not None:
            self._writer.release()
        if self._gif:
            self._gif[0].save(self.path, save_all=True, append_images=self._gif[1:],
                              duration=round(1000 * GIF_EVERY / self.fps), loop=0)


def camera_recorder(
    sim: Simulation, video: Path | None = None, frames_dir: Path | None = None
) -> CameraRecorder:
    """A recorder of ``sim`` that writes a video, PNG frames, or both."""
    recorder = CameraRecorder(sim, seed=sim.seed)
    if frames_dir is not None:
        recorder.sinks.append(PngFrames(frames_dir))
    if video is not None:
        recorder.sinks.append(
            VideoWriter(video, sim, sim.level.sensor.camera.fps, recorder.project)
        )
    return recorder
