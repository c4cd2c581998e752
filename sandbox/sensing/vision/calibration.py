"""Checkerboard calibration of the overhead camera, as one would do it with OpenCV.

The camera model is unknown to the estimator; what it gets is images:

1. *Held views*: a checkerboard held at random poses 0.8-2.2 m below the camera, tilted
   by 10-45 degrees and spread over the image, so that the corners sample the distorted
   periphery. Each view is ray-cast through the true camera model with 4 x 4
   supersampling over the rendered floor, lit unevenly and noised like a frame.
2. *Floor views*: the same board laid flat on the floor at known places (against tape
   marks), six of them covering the arena. Their corners, in arena metres, form one
   large planar view whose extrinsics are the camera's mounting pose.

Corners come from ``cv2.findChessboardCorners`` and ``cv2.cornerSubPix``;
``cv2.calibrateCamera`` fits K, the five coefficients (k1, k2, p1, p2, k3) and every
view's pose. The board's corner order is matched to its rough known placement (the role
an asymmetric or ChArUco board plays in practice), so that labels are never mirrored.
The result is saved as JSON with K, the coefficients, the image size, the RMS
reprojection error, the world-to-camera extrinsics and the floor homography.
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

from sandbox.sensing.vision.camera import Camera, CameraModel, CameraSpec, FloatArray
from sandbox.sensing.vision.render import CHECKER_DARK, CHECKER_LIGHT, FrameRenderer
from sandbox.world.errors import SandboxError
from sandbox.world.level import Arena, Level, validate_level

SCHEMA_VERSION = 1

Row3 = tuple[float, float, float]


class CalibrationError(SandboxError):
    """Calibration failed (too few boards found) or a calibration file is invalid."""


class BoardSpec(BaseModel):
    """A printed checkerboard."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    cols: int = Field(9, ge=3, description="Inner corners along the board's x axis.")
    rows: int = Field(6, ge=3, description="Inner corners along the board's y axis.")
    square_m: float = Field(0.09, gt=0, description="Side of one square [m].")
    margin_squares: float = Field(
        1.0, ge=0.5, description="White border around the squares [squares]."
    )

    def object_points(self) -> NDArray[np.float32]:
        """Inner corners in the board frame, row by row, (cols * rows, 3) [m]."""
        j, i = np.mgrid[0 : self.rows, 0 : self.cols]
        pts = np.zeros((self.rows * self.cols, 3), np.float32)
        pts[:, 0] = i.ravel() * self.square_m
        pts[:, 1] = j.ravel() * self.square_m
        return pts

    def outline(self) -> FloatArray:
        """The board's outer corners in its own frame, (4, 3) [m]."""
        s, m = self.square_m, self.margin_squares + 1.0
        x0, x1 = -m * s, (self.cols - 1 + m) * s
        y0, y1 = -m * s, (self.rows - 1 + m) * s
        return np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])

    @property
    def centre(self) -> FloatArray:
        """The centre of the inner corners in the board frame [m]."""
        return np.array(
            [(self.cols - 1) * self.square_m / 2, (self.rows - 1) * self.square_m / 2, 0.0]
        )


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


# --------------------------------------------------------------------------- board images


def _rotation(axis: FloatArray, angle: float) -> FloatArray:
    rot, _ = cv2.Rodrigues(np.asarray(axis, dtype=np.float64) * angle)
    return np.asarray(rot, dtype=np.float64)


def render_board(
    camera: Camera,
    background: NDArray[np.uint8],
    gain: NDArray[np.float32],
    board: BoardSpec,
    rotation: FloatArray,
    origin: FloatArray,
    rng: np.random.Generator,
) -> NDArray[np.uint8]:
    """Ray-cast a checkerboard through the true camera over a background: a grey image.

    Args:
        camera: the true camera.
        background: the lit floor background, (H, W, 3) BGR.
        gain: lighting gain per pixel (H, W).
        board: the board.
        rotation: board-to-world rotation (columns: board x, board y, normal).
        origin: world position of the board's first inner corner [m].
        rng: noise source (the camera's noise sigma).

    Returns:
        (H, W) uint8 grey image.
    """
    grey = cv2.cvtColor(background, cv2.COLOR_BGR2GRAY).astype(np.float32)
    outline = board.outline() @ rotation.T + origin
    edges = np.concatenate(
        [
            outline[i] + np.linspace(0, 1, 50)[:, None] * (outline[(i + 1) % 4] - outline[i])
            for i in range(4)
        ]
    )
    uv = camera.model.project(edges)
    x0, y0 = (max(int(v) - 3, 0) for v in uv.min(axis=0))
    x1 = min(int(uv[:, 0].max()) + 4, camera.width)
    y1 = min(int(uv[:, 1].max()) + 4, camera.height)
    rays = camera.pixel_rays[y0:y1, x0:x1].astype(np.float64)
    model = camera.model
    rt = model.rotation.T
    direction = rays @ rt[:, :2].T + rt[:, 2]
    normal = rotation[:, 2]
    centre = model.position
    lam = ((origin - centre) @ normal) / (direction @ normal)
    hit = centre + lam[..., None] * direction - origin
    bu = hit @ rotation[:, 0]
    bv = hit @ rotation[:, 1]
    dbu_dv, dbu_du = np.gradient(bu)
    dbv_dv, dbv_du = np.gradient(bv)
    s, m = board.square_m, board.margin_squares + 1.0
    lo_u, hi_u = -m * s, (board.cols - 1 + m) * s
    lo_v, hi_v = -m * s, (board.rows - 1 + m) * s
    n = 4
    offsets = (np.arange(n) + 0.5) / n - 0.5
    inside = np.zeros(bu.shape)
    value = np.zeros(bu.shape)
    for oy in offsets:
        for ox in offsets:
            su = bu + ox * dbu_du + oy * dbu_dv
            sv = bv + ox * dbv_du + oy * dbv_dv
            on_board = (su >= lo_u) & (su < hi_u) & (sv >= lo_v) & (sv < hi_v) & (lam > 0)
            a = np.floor(su / s)
            b = np.floor(sv / s)
            checker = (a >= -1) & (a <= board.cols - 1) & (b >= -1) & (b <= board.rows - 1)
            dark = checker & ((a + b) % 2 == 0)
            inside += on_board
            value += on_board * np.where(dark, CHECKER_DARK, CHECKER_LIGHT)
    inside /= n * n
    value /= n * n
    patch = grey[y0:y1, x0:x1]
    grey[y0:y1, x0:x1] = value * gain[y0:y1, x0:x1] + (1.0 - inside) * patch
    sigma = camera.spec.noise_sigma
    if sigma > 0:
        grey += np.asarray(rng.normal(0.0, sigma, grey.shape), dtype=np.float32)
    result: NDArray[np.uint8] = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    return result


def _in_view(camera: Camera, points: FloatArray, margin_px: float) -> bool:
    if not camera.model.visible(points).all():
        return False
    uv = camera.model.project(points)
    return bool(
        (uv[:, 0] >= margin_px).all()
        and (uv[:, 0] <= camera.width - 1 - margin_px).all()
        and (uv[:, 1] >= margin_px).all()
        and (uv[:, 1] <= camera.height - 1 - margin_px).all()
    )


def _held_pose(
    camera: Camera, board: BoardSpec, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """A random board pose, fully in view: tilted, at 0.8-2.2 m from the camera."""
    model = camera.model
    rt = model.rotation.T
    for _ in range(2000):
        u = rng.uniform(0.1, 0.9) * camera.width
        v = rng.uniform(0.1, 0.9) * camera.height
        ray = model.undistort(np.array([[u, v]]))[0]
        direction = rt @ np.array([ray[0], ray[1], 1.0])
        direction /= np.linalg.norm(direction)
        distance = rng.uniform(0.8, 2.2)
        centre = model.position + distance * direction
        # Face the camera, then tilt about a random in-plane axis and spin about the normal.
        normal = -direction
        spin = rng.uniform(-math.pi, math.pi)
        tilt = math.radians(rng.uniform(10.0, 45.0))
        axis_angle = rng.uniform(-math.pi, math.pi)
        helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        bx = np.cross(helper, normal)
        bx /= np.linalg.norm(bx)
        by = np.cross(normal, bx)
        base = np.column_stack([bx, by, normal])
        tilt_axis = math.cos(axis_angle) * bx + math.sin(axis_angle) * by
        rotation = _rotation(tilt_axis, tilt) @ _rotation(normal, spin) @ base
        origin = centre - rotation @ board.centre
        if centre[2] < 0.1:
            continue
        if _in_view(camera, board.outline() @ rotation.T + origin, 6.0):
            return rotation, origin
    raise CalibrationError("could not place a board in view; is the board larger than the view?")


def _floor_placements(arena: Arena, board: BoardSpec) -> list[tuple[FloatArray, FloatArray]]:
    """Six floor placements of the board, axis-aligned, covering the arena."""
    rotation = np.diag([1.0, -1.0, -1.0])  # board x = world x, board y = world -y, face up
    out = []
    for fx in (0.25, 0.75):
        for fy in (0.17, 0.5, 0.83):
            centre = np.array([fx * arena.width_m, fy * arena.height_m, 0.0])
            out.append((rotation, centre - rotation @ board.centre))
    return out


def _corners(image: NDArray[np.uint8], board: BoardSpec) -> NDArray[np.float32] | None:
    size = (board.cols, board.rows)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(image, size, flags=flags)
    if not found:
        return None
    spacing = float(np.median(np.linalg.norm(np.diff(corners.reshape(-1, 2), axis=0), axis=1)))
    half = int(np.clip(0.4 * spacing, 2, 8))
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
    refined = cv2.cornerSubPix(image, corners, (half, half), (-1, -1), criteria)
    return np.asarray(refined, dtype=np.float32)


def _match_order(
    corners: NDArray[np.float32], expected: FloatArray, board: BoardSpec
) -> NDArray[np.float32]:
    """Relabel detected corners (rotations and mirrors of the grid) to match ``expected``."""
    grid = corners.reshape(board.rows, board.cols, 2)
    candidates = [grid, grid[::-1, ::-1], grid[::-1, :], grid[:, ::-1]]
    target = expected.reshape(board.rows, board.cols, 2)
    best = min(candidates, key=lambda g: float(np.sum((g - target) ** 2)))
    result: NDArray[np.float32] = np.ascontiguousarray(best.reshape(-1, 1, 2), dtype=np.float32)
    return result


def _empty_level(arena: Arena) -> Level:
    return validate_level(
        {
            "name": "calibration",
            "arena": arena.model_dump(),
            "start": {"x_m": arena.width_m / 2, "y_m": arena.height_m / 2},
            "trajectory": {"kind": "line", "start_m": [arena.width_m / 2, arena.height_m / 2]},
        }
    )


def calibrate(
    camera: CameraSpec,
    rng: np.random.Generator,
    n_views: int = 16,
    *,
    arena: Arena | None = None,
    board: BoardSpec | None = None,
) -> Calibration:
    """Calibrate ``camera`` from rendered checkerboard views.

    Args:
        camera: the (true) camera to calibrate.
        rng: the random stream (board poses, floor texture, noise).
        n_views: held board views (six floor views are added).
        arena: the arena (default: the paper's 2.4 m x 2.7 m).
        board: the checkerboard (default: 9 x 6 inner corners, 90 mm squares).

    Returns:
        The calibration.

    Raises:
        CalibrationError: fewer than four held views were found, or a floor view was not.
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

    object_points: list[NDArray[np.float32]] = []
    image_points: list[NDArray[np.float32]] = []
    for _ in range(n_views):
        rotation, origin = _held_pose(cam, board, rng)
        image = render_board(cam, background, gain, board, rotation, origin, rng)
        corners = _corners(image, board)
        if corners is None:
            continue
        # The rough placement (nominal camera, no distortion) fixes the corner labels.
        expected = nominal.project(obj.astype(np.float64) @ rotation.T + origin)
        object_points.append(obj)
        image_points.append(_match_order(corners, expected, board))
    if len(object_points) < 4:
        raise CalibrationError(f"only {len(object_points)} of {n_views} held boards were found")

    floor_world: list[NDArray[np.float32]] = []
    floor_image: list[NDArray[np.float32]] = []
    for rotation, origin in _floor_placements(arena, board):
        world = obj.astype(np.float64) @ rotation.T + origin
        image = render_board(cam, background, gain, board, rotation, origin, rng)
        corners = _corners(image, board)
        if corners is None:
            raise CalibrationError(f"the floor board at {origin[:2].round(2)} m was not found")
        floor_world.append(world.astype(np.float32))
        floor_image.append(_match_order(corners, nominal.project(world), board))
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
    )
