"""The overhead camera: its specification and OpenCV's pinhole-plus-distortion model.

The paper's experiments (section V) close the loop through a webcam at 15 frames per
second above a 2.4 m x 2.7 m arena. :class:`CameraSpec` describes such a camera: image
size, intrinsics, lens distortion, mounting pose, sensor noise, exposure, frame rate and
latency. :class:`CameraModel` is the geometry alone (K, distortion, extrinsics), the same
equations as ``cv2.projectPoints``:

    x' = X_c / Z_c,  y' = Y_c / Z_c,  r^2 = x'^2 + y'^2
    x'' = x' (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x' y' + p2 (r^2 + 2 x'^2)
    y'' = y' (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y'^2) + 2 p2 x' y'
    u = fx x'' + cx,  v = fy y'' + cy

Frames: the world is the arena's (x right, y up, z up, floor at z = 0, metres); the camera
frame is OpenCV's (x right, y down, z along the optical axis); pixel centres sit at
integer (u, v), u to the right and v *down* the image. The nominal camera looks straight
down with image u along world +x and image v along world -y.

:class:`Camera` builds the true model from a spec and an arena, and the *nominal* model an
uncalibrated estimator would assume: the same focal length, principal point and mounting
position, but no lens distortion and no tilt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.world.level import Arena

FloatArray = NDArray[np.float64]

UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 60, 1e-10)
"""Iterate ``cv2.undistortPoints`` to convergence (its default of 5 iterations leaves
errors of a pixel or more in the corners with this much distortion)."""

from sandbox.sensing.vision.spec import CameraSpec, Distortion, valid_radius  # noqa: E402

__all__ = ["Camera", "CameraModel", "CameraSpec", "Distortion", "valid_radius"]


def mounting_rotation(roll_deg: float, pitch_deg: float, yaw_deg: float) -> FloatArray:
    """World-to-camera rotation for a downward camera tilted by roll, pitch and yaw.

    The camera-to-world rotation is Rz(yaw) Ry(pitch) Rx(roll) B, with B = diag(1, -1, -1)
    the straight-down camera (camera x = world x, camera y = world -y, optical axis =
    world -z); angles are about the world axes [deg].
    """
    a, b, c = (math.radians(v) for v in (roll_deg, pitch_deg, yaw_deg))
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    cam_to_world = rz @ ry @ rx @ np.diag([1.0, -1.0, -1.0])
    return np.ascontiguousarray(cam_to_world.T)


@dataclass(frozen=True, eq=False)
class CameraModel:
    """OpenCV's camera model: intrinsics K, distortion and world-to-camera extrinsics.

    Attributes:
        camera_matrix: ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` [px].
        dist_coeffs: (k1, k2, p1, p2, k3) [-], or OpenCV's 12 terms (k1, k2, p1, p2, k3,
            k4, k5, k6, s1, s2, s3, s4) with k4-k6 zero (a lens with thin-prism terms).
        rotation: R, world-to-camera rotation (X_c = R X_w + t).
        translation: t [m].
        width: image width [px].
        height: image height [px].
    """

    camera_matrix: FloatArray
    dist_coeffs: FloatArray
    rotation: FloatArray
    translation: FloatArray
    width: int
    height: int
    valid_r2: float = field(init=False, repr=False)
    """Square of the normalised radius up to which the distortion model is valid."""
    position: FloatArray = field(init=False, repr=False)
    """The optical centre in world coordinates, C = -R^T t [m]."""

    def __post_init__(self) -> None:
        d = self.dist_coeffs
        r_max = valid_radius((float(d[0]), float(d[1]), float(d[2]), float(d[3]), float(d[4])))
        object.__setattr__(self, "valid_r2", r_max * r_max)
        object.__setattr__(self, "position", -self.rotation.T @ self.translation)

    @property
    def rvec(self) -> FloatArray:
        """The rotation as a Rodrigues vector (for ``cv2.projectPoints``)."""
        rvec, _ = cv2.Rodrigues(self.rotation)
        return np.asarray(rvec, dtype=np.float64).reshape(3)

    @property
    def floor_scale_px_per_m(self) -> float:
        """Nominal image scale on the floor below the camera, fx / height [px/m]."""
        return float(self.camera_matrix[0, 0] / self.position[2])

    def to_camera(self, points: FloatArray) -> FloatArray:
        """World points (N, 3) [m] to camera coordinates (N, 3) [m]."""
        result: FloatArray = points @ self.rotation.T + self.translation
        return result

    def distort(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Normalised undistorted coordinates to pixels (N, 2), OpenCV's equations."""
        k1, k2, p1, p2, k3 = (float(c) for c in self.dist_coeffs[:5])
        k = self.camera_matrix
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xy2 = 2.0 * x * y
        xd = x * radial + p1 * xy2 + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + p2 * xy2
        if self.dist_coeffs.shape[0] >= 12:  # thin prism: x += s1 r^2 + s2 r^4, y likewise
            s1, s2, s3, s4 = (float(c) for c in self.dist_coeffs[8:12])
            xd = xd + r2 * (s1 + s2 * r2)
            yd = yd + r2 * (s3 + s4 * r2)
        out = np.empty((x.shape[0], 2))
        out[:, 0] = k[0, 0] * xd + k[0, 1] * yd + k[0, 2]
        out[:, 1] = k[1, 1] * yd + k[1, 2]
        return out

    def project(self, points: FloatArray) -> FloatArray:
        """Project world points (N, 3) [m] to pixels (N, 2), like ``cv2.projectPoints``."""
        pc = self.to_camera(points)
        inv_z = 1.0 / pc[:, 2]
        return self.distort(pc[:, 0] * inv_z, pc[:, 1] * inv_z)

    def visible(self, points: FloatArray) -> NDArray[np.bool_]:
        """Which world points (N, 3) lie in front of the camera, where the model is valid.

        Points beyond the radius where the distortion polynomial turns back are not
        visible (they would otherwise fold back into the image).
        """
        pc = self.to_camera(points)
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            r2 = (pc[:, 0] ** 2 + pc[:, 1] ** 2) / (z * z)
        result: NDArray[np.bool_] = (z > 1e-3) & (r2 < self.valid_r2)
        return result

    def undistort(self, pixels: FloatArray) -> FloatArray:
        """Pixels (N, 2) to normalised undistorted coordinates (N, 2) [-]."""
        pts = np.ascontiguousarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        out = cv2.undistortPoints(
            pts, self.camera_matrix, self.dist_coeffs, None, None, None, UNDISTORT_CRITERIA
        )
        return np.asarray(out, dtype=np.float64).reshape(-1, 2)

    def rays_to_plane(self, normalised: FloatArray, z_m: float) -> FloatArray:
        """Intersect the rays of normalised coordinates (..., 2) with the plane z = z_m.

        Returns:
            World (x, y) [m] of the intersections, shape (..., 2).
        """
        rt = self.rotation.T
        c = self.position
        d = normalised @ rt[:, :2].T + rt[:, 2]
        lam = (z_m - c[2]) / d[..., 2:3]
        result: FloatArray = c[:2] + lam * d[..., :2]
        return result

    def pixels_to_plane(self, pixels: FloatArray, z_m: float) -> FloatArray:
        """Map pixels (N, 2) to world (x, y) (N, 2) [m] on the horizontal plane z = z_m."""
        return self.rays_to_plane(self.undistort(pixels), z_m)

    def plane_homography(self, z_m: float) -> FloatArray:
        """Homography from undistorted pixels (K applied) to world (x, y) on z = z_m.

        With ``[u, v, 1] ~ K [r1 r2 (z r3 + t)] [x, y, 1]``, this is the inverse of that 3 x 3
        matrix, scaled so that its last entry is 1.
        """
        r = self.rotation
        forward = self.camera_matrix @ np.column_stack(
            [r[:, 0], r[:, 1], z_m * r[:, 2] + self.translation]
        )
        inv = np.asarray(np.linalg.inv(forward), dtype=np.float64)
        return inv / float(inv[2, 2])

    @classmethod
    def from_values(
        cls,
        camera_matrix: FloatArray,
        dist_coeffs: FloatArray,
        rvec: FloatArray,
        tvec: FloatArray,
        width: int,
        height: int,
    ) -> CameraModel:
        """Build a model from OpenCV's (K, dist, rvec, tvec)."""
        rotation, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3))
        return cls(
            np.asarray(camera_matrix, dtype=np.float64).reshape(3, 3),
            np.asarray(dist_coeffs, dtype=np.float64).reshape(5),
            np.ascontiguousarray(rotation, dtype=np.float64),
            np.asarray(tvec, dtype=np.float64).reshape(3),
            width,
            height,
        )


def _intrinsics(spec: CameraSpec) -> FloatArray:
    cx = spec.principal_x_px if spec.principal_x_px is not None else (spec.width_px - 1) / 2
    cy = spec.principal_y_px if spec.principal_y_px is not None else (spec.height_px - 1) / 2
    return np.array([[spec.focal_px, 0.0, cx], [0.0, spec.focal_px, cy], [0.0, 0.0, 1.0]])


def _position(spec: CameraSpec, arena: Arena) -> FloatArray:
    x = spec.position_x_m if spec.position_x_m is not None else arena.width_m / 2
    y = spec.position_y_m if spec.position_y_m is not None else arena.height_m / 2
    return np.array([x, y, spec.height_m])


@lru_cache(maxsize=8)
def _pixel_rays(
    camera_matrix: tuple[float, ...], dist_coeffs: tuple[float, ...], width: int, height: int
) -> NDArray[np.float32]:
    """Per-pixel normalised rays (memoised: a pure function of the intrinsics)."""
    model = CameraModel(
        np.array(camera_matrix).reshape(3, 3),
        np.array(dist_coeffs),
        np.eye(3),
        np.zeros(3),
        width,
        height,
    )
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    pixels = np.stack([u, v], axis=-1).reshape(-1, 2)
    rays = model.undistort(pixels).reshape(height, width, 2).astype(np.float32)
    rays.flags.writeable = False
    return rays


class Camera:
    """The simulated camera: its true model, the nominal one, and per-pixel rays.

    Args:
        spec: the camera specification.
        arena: the arena it looks at (sets the default mounting position).
    """

    def __init__(self, spec: CameraSpec, arena: Arena | None = None) -> None:
        self.spec = spec
        self.arena = arena if arena is not None else Arena()
        position = _position(spec, self.arena)
        rotation = mounting_rotation(spec.roll_deg, spec.pitch_deg, spec.yaw_deg)
        self.model = CameraModel(
            _intrinsics(spec),
            np.array(spec.true_dist_coeffs, dtype=np.float64),
            rotation,
            -rotation @ position,
            spec.width_px,
            spec.height_px,
        )
        nominal_rotation = mounting_rotation(0.0, 0.0, 0.0)
        self.nominal_model = CameraModel(
            _intrinsics(spec),
            np.zeros(5),
            nominal_rotation,
            -nominal_rotation @ position,
            spec.width_px,
            spec.height_px,
        )

    @property
    def width(self) -> int:
        """Image width [px]."""
        return self.spec.width_px

    @property
    def height(self) -> int:
        """Image height [px]."""
        return self.spec.height_px

    def project(self, points: FloatArray) -> FloatArray:
        """World points (N, 3) [m] to pixels (N, 2) through the true model."""
        return self.model.project(points)

    @cached_property
    def pixel_rays(self) -> NDArray[np.float32]:
        """Normalised undistorted coordinates of every pixel centre, shape (H, W, 2).

        The exact inverse of the distortion (iterated to convergence), so that the
        ray-cast background and the projected moving objects agree. Read-only; shared
        between cameras with the same intrinsics.
        """
        k = self.model.camera_matrix
        key = (tuple(float(v) for v in k.ravel()), tuple(float(v) for v in self.model.dist_coeffs))
        return _pixel_rays(key[0], key[1], self.width, self.height)

    def floor_points(self, z_m: float = 0.0) -> FloatArray:
        """World (x, y) [m] where each pixel's ray meets the plane z = z_m, shape (H, W, 2)."""
        return self.model.rays_to_plane(self.pixel_rays.astype(np.float64), z_m)
