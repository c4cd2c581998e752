"""Checkerboards for calibrating the overhead camera: the board, its images, its poses.

A board is ray-cast through the true camera over the lit floor (4 x 4 supersampling),
noised like a frame and, as one would hold a board still and average frames, the noise of
the mean of ``n_average`` frames. Held poses are random, tilted and spread over the image;
floor placements are chosen from what the camera sees: the board laid flat wherever it
lies wholly in the image, spread over the view.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from sandbox.sensing.vision.camera import Camera, FloatArray
from sandbox.sensing.vision.scene import CHECKER_DARK, CHECKER_LIGHT
from sandbox.world.errors import SandboxError
from sandbox.world.level import Arena


class CalibrationError(SandboxError):
    """Calibration failed (the arena is not visible) or a calibration file is invalid."""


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
    n_average: int = 1,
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
        n_average: frames averaged; a still board's mean of n frames carries the mean of
            n independent noise samples, sigma / sqrt(n), drawn as such.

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
    sigma = camera.spec.noise_sigma / math.sqrt(max(n_average, 1))
    if sigma > 0:
        grey += np.asarray(rng.normal(0.0, sigma, grey.shape), dtype=np.float32)
    result: NDArray[np.uint8] = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    return result


def in_view(camera: Camera, points: FloatArray, margin_px: float) -> bool:
    """Whether world ``points`` all project inside the image, ``margin_px`` from its edges."""
    if not camera.model.visible(points).all():
        return False
    uv = camera.model.project(points)
    return bool(
        (uv[:, 0] >= margin_px).all()
        and (uv[:, 0] <= camera.width - 1 - margin_px).all()
        and (uv[:, 1] >= margin_px).all()
        and (uv[:, 1] <= camera.height - 1 - margin_px).all()
    )


def held_pose(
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
        if in_view(camera, board.outline() @ rotation.T + origin, 6.0):
            return rotation, origin
    raise CalibrationError("could not place a board in view; is the board larger than the view?")


def floor_placements(
    camera: Camera, arena: Arena, board: BoardSpec, count: int = 6
) -> list[tuple[FloatArray, FloatArray]]:
    """Up to ``count`` flat, axis-aligned board placements on the arena floor, all in view.

    Candidates lie on a 5 cm grid over the arena; those whose board is wholly in the
    image (6 px margin) are kept, and ``count`` of them chosen spread over the image:
    first the one nearest the image centre, then each time the one farthest (in pixels)
    from those chosen. Empty when no board fits in the visible part of the arena.
    """
    rotation = np.diag([1.0, -1.0, -1.0])  # board x = world x, board y = world -y, face up
    outline = board.outline()
    found: list[tuple[FloatArray, FloatArray, FloatArray]] = []
    for x in np.arange(0.0, arena.width_m + 1e-9, 0.05):
        for y in np.arange(0.0, arena.height_m + 1e-9, 0.05):
            origin = np.array([x, y, 0.0]) - rotation @ board.centre
            corners = outline @ rotation.T + origin
            if corners[:, :2].min() < -1e-9 or (corners[:, 0] > arena.width_m + 1e-9).any():
                continue
            if (corners[:, 1] > arena.height_m + 1e-9).any():
                continue
            if in_view(camera, corners, 6.0):
                uv = camera.model.project(np.array([[x, y, 0.0]]))[0]
                found.append((rotation, origin, uv))
    if not found:
        return []
    uvs = np.array([f[2] for f in found])
    centre = np.array([(camera.width - 1) / 2, (camera.height - 1) / 2])
    chosen = [int(np.argmin(np.linalg.norm(uvs - centre, axis=1)))]
    dist = np.linalg.norm(uvs - uvs[chosen[0]], axis=1)
    while len(chosen) < min(count, len(found)):
        nxt = int(np.argmax(dist))
        if dist[nxt] <= 0:
            break
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(uvs - uvs[nxt], axis=1))
    return [(found[i][0], found[i][1]) for i in chosen]


def coverage(image_points: list[NDArray[np.float32]], width: int, height: int) -> float:
    """Fraction of an 8 x 6 grid of image cells that hold at least one corner [0-1]."""
    cells = np.zeros((6, 8), bool)
    for pts in image_points:
        uv = pts.reshape(-1, 2)
        i = np.clip((uv[:, 1] / height * 6).astype(int), 0, 5)
        j = np.clip((uv[:, 0] / width * 8).astype(int), 0, 7)
        cells[i, j] = True
    return float(cells.mean())


def find_corners(image: NDArray[np.uint8], board: BoardSpec) -> NDArray[np.float32] | None:
    """The board's inner corners, refined to sub-pixel (None: not found)."""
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


def match_order(
    corners: NDArray[np.float32], expected: FloatArray, board: BoardSpec
) -> NDArray[np.float32]:
    """Relabel detected corners (rotations and mirrors of the grid) to match ``expected``."""
    grid = corners.reshape(board.rows, board.cols, 2)
    candidates = [grid, grid[::-1, ::-1], grid[::-1, :], grid[:, ::-1]]
    target = expected.reshape(board.rows, board.cols, 2)
    best = min(candidates, key=lambda g: float(np.sum((g - target) ** 2)))
    result: NDArray[np.float32] = np.ascontiguousarray(best.reshape(-1, 1, 2), dtype=np.float32)
    return result
