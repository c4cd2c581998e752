"""Checkerboard calibration of the overhead camera, as one would do it with OpenCV.

The camera model is unknown to the estimator; what it gets is images:

1. *Held views*: a checkerboard held at random poses 0.8-2.2 m below the camera, tilted
   by 10-45 degrees and spread over the image, so that the corners sample the distorted
   periphery. Each view is ray-cast through the true camera model with 4 x 4
   supersampling over the rendered floor, lit unevenly and noised like a frame; a view
   is the mean of several frames when the camera is noisy.
2. *Floor views*: the same board laid flat on the floor at known places (against tape
   marks), six of them chosen where the camera sees the arena, spread over the image.
   Their corners, in arena metres, form one large planar view whose extrinsics are the
   camera's mounting pose.

Corners come from ``cv2.findChessboardCorners`` and ``cv2.cornerSubPix``;
``cv2.calibrateCamera`` fits K, the five coefficients (k1, k2, p1, p2, k3) and every
view's pose. The board's corner order is matched to its rough known placement (the role
an asymmetric or ChArUco board plays in practice), so that labels are never mirrored.
The result is saved as JSON with K, the coefficients, the image size, the RMS
reprojection error, the image coverage of the corners, the world-to-camera extrinsics
and the floor homography.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from sandbox.sensing.vision.boards import (
    BoardSpec,
    CalibrationError,
    coverage,
    find_corners,
    floor_placements,
    held_pose,
    match_order,
    render_board,
)
from sandbox.sensing.vision.camera import Camera, CameraModel, CameraSpec, FloatArray
from sandbox.sensing.vision.render import FrameRenderer
from sandbox.world.level import Arena, Level, validate_level

__all__ = ["BoardSpec", "Calibration", "CalibrationError", "calibrate"]

SCHEMA_VERSION = 1

Row3 = tuple[float, float, float]


class Calibration(BaseModel):
    """A camera calibration: intrinsics, distortion and the floor extrinsics.

    Pixels map to arena metres on a plane z = h by undistorting them with
    (``camera_matrix``, ``dist_coeffs``) and intersecting their rays with the plane,
    using the world-to-camera pose (``rvec``, ``tvec``): see :meth:`model`.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    schema_version: Literal[1] = Field(1, description="Calibration file schema version.")
    image_width_px: int = Field(description="Image width [px].")
    image_height_px: int = Field(description="Image height [px].")
    camera_matrix: tuple[Row3, Row3, Row3] = Field(description="K [px].")
    dist_coeffs: tuple[float, float, float, float, float] = Field(
        description="Distortion (k1, k2, p1, p2, k3) [-]."
    )
    rms_px: float = Field(description="RMS reprojection error over all corners [px].")
    rvec: Row3 = Field(description="World-to-camera rotation, Rodrigues vector [rad].")
    tvec: Row3 = Field(description="World-to-camera translation [m].")
    floor_homography: tuple[Row3, Row3, Row3] = Field(
        description="Undistorted pixels (K applied) to floor (x, y) [m], z = 0."
    )
    floor_rms_px: float = Field(description="RMS reprojection error of the floor corners [px].")
    n_views: int = Field(description="Board views used (held and floor).")
    board: BoardSpec = Field(default_factory=BoardSpec)
    coverage: float = Field(
        0.0, description="Fraction of an 8 x 6 grid of image cells holding a corner [0-1]."
    )
    frames_averaged: int = Field(1, description="Frames averaged per board view.")

    def model(self) -> CameraModel:
        """The calibrated camera model."""
        return CameraModel.from_values(
            np.array(self.camera_matrix),
            np.array(self.dist_coeffs),
            np.array(self.rvec),
            np.array(self.tvec),
            self.image_width_px,
            self.image_height_px,
        )

    def save(self, path: str | Path) -> None:
        """Write the calibration as JSON."""
        Path(path).write_text(
            json.dumps(self.model_dump(mode="json"), indent=2) + "\n", encoding="utf-8"
        )

    @classmethod
    def load(cls, path: str | Path) -> Calibration:
        """Read a calibration written by :meth:`save`.

        Raises:
            CalibrationError: the file is missing, not JSON, or not a calibration.
        """
        try:
            raw = json.loads(Path(path).read_text(encoding="utf-8"))
            return cls.model_validate(raw)
        except (OSError, ValueError) as exc:
            raise CalibrationError(f"{path}: not a readable calibration file: {exc}") from None


def _empty_level(arena: Arena) -> Level:
    return validate_level(
        {
            "name": "calibration",
            "arena": arena.model_dump(),
            "start": {"x_m": arena.width_m / 2, "y_m": arena.height_m / 2},
            "trajectory": {"kind": "line", "start_m": [arena.width_m / 2, arena.height_m / 2]},
        }
    )


def frames_to_average(noise_sigma: float) -> int:
    """Frames to average per board view: enough to bring the noise to 4 grey levels (<= 64)."""
    return int(min(64, max(1, math.ceil((noise_sigma / 4.0) ** 2))))


def calibrate(
    camera: CameraSpec,
    rng: np.random.Generator,
    n_views: int = 16,
    *,
    arena: Arena | None = None,
    board: BoardSpec | None = None,
) -> Calibration:
    """Calibrate ``camera`` from rendered checkerboard views.

    Held views are drawn until ``n_views`` are found (at most three times as many
    tries); six floor views are placed where the camera sees the arena
    (:func:`~sandbox.sensing.vision.boards.floor_placements`). Each view is the mean of
    :func:`frames_to_average` frames.

    Args:
        camera: the (true) camera to calibrate.
        rng: the random stream (board poses, floor texture, noise).
        n_views: held board views wanted.
        arena: the arena (default: the paper's 2.4 m x 2.7 m).
        board: the checkerboard (default: 9 x 6 inner corners, 90 mm squares).

    Returns:
        The calibration, with its reprojection errors and image coverage.

    Raises:
        CalibrationError: the arena is not visible (no floor board fits in the view or
            none was found), or fewer than four held views were found.
    """
    arena = arena if arena is not None else Arena()
    board = board if board is not None else BoardSpec()
    cam = Camera(camera, arena)
    renderer = FrameRenderer(_empty_level(arena), cam, rng)
    background = np.array(renderer.background)
    gain = renderer.gain
    nominal = cam.nominal_model
    obj = board.object_points()
    size = (cam.width, cam.height)
    n_avg = frames_to_average(camera.noise_sigma)

    placements = floor_placements(cam, arena, board)
    if not placements:
        raise CalibrationError(
            "the arena is not visible: no floor board fits in the camera's view of it"
        )
    object_points: list[NDArray[np.float32]] = []
    image_points: list[NDArray[np.float32]] = []
    for _ in range(3 * n_views):
        if len(object_points) == n_views:
            break
        rotation, origin = held_pose(cam, board, rng)
        image = render_board(cam, background, gain, board, rotation, origin, rng, n_avg)
        corners = find_corners(image, board)
        if corners is None:
            continue
        # The rough placement (nominal camera, no distortion) fixes the corner labels.
        expected = nominal.project(obj.astype(np.float64) @ rotation.T + origin)
        object_points.append(obj)
        image_points.append(match_order(corners, expected, board))
    if len(object_points) < 4:
        raise CalibrationError(f"only {len(object_points)} of {3 * n_views} held boards were found")

    floor_world: list[NDArray[np.float32]] = []
    floor_image: list[NDArray[np.float32]] = []
    for rotation, origin in placements:
        world = obj.astype(np.float64) @ rotation.T + origin
        image = render_board(cam, background, gain, board, rotation, origin, rng, n_avg)
        corners = find_corners(image, board)
        if corners is None:
            continue
        floor_world.append(world.astype(np.float32))
        floor_image.append(match_order(corners, nominal.project(world), board))
    if not floor_world:
        raise CalibrationError(
            f"the arena is not visible: none of {len(placements)} floor boards was found"
        )
    object_points.append(np.concatenate(floor_world))
    image_points.append(np.concatenate(floor_image))

    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 300, 1e-12)
    rms, k_found, dist_found, rvecs, tvecs = cv2.calibrateCamera(
        object_points, image_points, size, None, None, flags=0, criteria=criteria
    )
    rvec = np.asarray(rvecs[-1], dtype=np.float64).reshape(3)
    tvec = np.asarray(tvecs[-1], dtype=np.float64).reshape(3)
    dist = np.asarray(dist_found, dtype=np.float64).reshape(-1)[:5]
    k = np.asarray(k_found, dtype=np.float64)
    model = CameraModel.from_values(k, dist, rvec, tvec, cam.width, cam.height)
    floor = object_points[-1].astype(np.float64)
    residual = model.project(floor) - image_points[-1].reshape(-1, 2)
    floor_rms = float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))
    hom = model.plane_homography(0.0)

    def rows(a: FloatArray) -> tuple[Row3, Row3, Row3]:
        r = [(float(v[0]), float(v[1]), float(v[2])) for v in a]
        return (r[0], r[1], r[2])

    return Calibration(
        image_width_px=cam.width,
        image_height_px=cam.height,
        camera_matrix=rows(np.asarray(k)),
        dist_coeffs=(
            float(dist[0]),
            float(dist[1]),
            float(dist[2]),
            float(dist[3]),
            float(dist[4]),
        ),
        rms_px=float(rms),
        rvec=(float(rvec[0]), float(rvec[1]), float(rvec[2])),
        tvec=(float(tvec[0]), float(tvec[1]), float(tvec[2])),
        floor_homography=rows(hom),
        floor_rms_px=floor_rms,
        n_views=len(object_points) - 1 + len(floor_world),
        board=board,
        coverage=coverage(image_points, cam.width, cam.height),
        frames_averaged=n_avg,
    )
