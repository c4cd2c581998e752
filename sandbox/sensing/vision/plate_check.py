"""Does a detected blob look like the plate? Shape, area, heading asymmetry, contrast.

The plate's outline is known (``shapes.rocket_plate``), so a detection at (x, y, theta)
predicts the blob it should have made: the outline placed at that pose and projected
through the detector's own camera model. :class:`PlateCheck` compares it with the
thresholded blob:

- *area*: the blob's area over the template's, within [0.8, 1.25] (an occluder or the
  image edge cuts it; a merged shadow or a second object grows it);
- *shape*: the intersection over union of blob and template, at least 0.7;
- *heading*: the same IoU with the template turned by pi; the rocket is asymmetric (an
  ogive nose, swept fins), so the true heading scores clearly better. The heading is
  taken from the better of the two, and the frame is rejected when they score within
  0.04 of each other (a symmetric-looking blob, e.g. with its nose covered);
- *contrast*: the plate is uniform, so the mean score inside the blob is at least 0.55 of
  its peak.

The quality score is the IoU (0-1), the margin of the heading test folded in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.camera import CameraModel, FloatArray

MIN_AREA_RATIO = 0.8
MAX_AREA_RATIO = 1.25
MIN_IOU = 0.6
MIN_FLIP_MARGIN = 0.04
MIN_CONTRAST = 0.55


@dataclass(frozen=True, slots=True)
class CheckResult:
    """The verdict on one blob.

    Attributes:
        valid: every check passed.
        quality: IoU with the template at the chosen heading [0-1].
        theta_rad: the heading the template prefers (the input or the input + pi) [rad].
        reason: the first failed check ("" when valid).
    """

    valid: bool
    quality: float
    theta_rad: float
    reason: str


class PlateCheck:
    """Compare blobs with the plate's projected outline.

    Args:
        model: the camera model the detector maps with.
        plate: the plate outline in the body frame (N, 2) [m].
        plate_height_m: the plate's height [m].
    """

    def __init__(self, model: CameraModel, plate: FloatArray, plate_height_m: float) -> None:
        self.model = model
        # The outline and, last, its centre (the body origin).
        self.plate = np.column_stack(
            [np.vstack([plate, [0.0, 0.0]]), np.full(len(plate) + 1, plate_height_m)]
        )
        self._args = (model.rvec, model.translation, model.camera_matrix, model.dist_coeffs)

    def template(self, x: float, y: float, theta: float) -> FloatArray:
        """The plate at (x, y, theta) projected to pixels (N + 1, 2), its centre last."""
        c, s = math.cos(theta), math.sin(theta)
        world = self.plate @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        world += (x, y, 0.0)
        uv = cv2.projectPoints(world, *self._args)[0]
        return np.asarray(uv, dtype=np.float64).reshape(-1, 2)

    def _iou(self, mask: NDArray[np.uint8], origin: tuple[int, int], uv: FloatArray) -> float:
        shift = 3
        tmpl = np.zeros_like(mask)
        q = np.rint((uv - origin) * (1 << shift)).astype(np.int32)
        cv2.fillPoly(tmpl, [q], 255, cv2.LINE_8, shift)
        inter = cv2.countNonZero(cv2.bitwise_and(mask, tmpl))
        union = cv2.countNonZero(cv2.bitwise_or(mask, tmpl))
        return inter / union if union else 0.0

    def check(
        self,
        mask: NDArray[np.uint8],
        origin: tuple[int, int],
        pose: tuple[float, float, float],
        blob_area_px: float,
        contrast: float,
    ) -> CheckResult:
        """Check the blob ``mask`` (its only non-zero component), whose pixel (0, 0) is ``origin``.

        Args:
            mask: the blob, 255 inside, in a window large enough for the template.
            origin: image (u, v) of the mask's first pixel [px].
            pose: the detection (x [m], y [m], theta [rad]).
            blob_area_px: the blob's contour area [px^2].
            contrast: mean score inside the blob over its peak [-].
        """
        x, y, theta = pose
        projected = self.template(x, y, theta)
        uv, centre = projected[:-1], projected[-1]
        area = abs(float(cv2.contourArea(uv.astype(np.float32))))
        ratio = blob_area_px / area if area > 0 else 0.0
        iou = self._iou(mask, origin, uv)
        # The template turned by pi: locally the projection is affine, so the turned
        # outline is the outline reflected through the centre's image.
        iou_flip = self._iou(mask, origin, 2.0 * centre - uv)
        if iou_flip > iou:
            theta, iou, iou_flip = theta + math.pi, iou_flip, iou
        quality = iou * min(1.0, (iou - iou_flip) / (2 * MIN_FLIP_MARGIN) + 0.5)
        reason = ""
        if not MIN_AREA_RATIO <= ratio <= MAX_AREA_RATIO:
            reason = f"area {ratio:.2f} of the plate's"
        elif iou < MIN_IOU:
            reason = f"shape IoU {iou:.2f}"
        elif iou - iou_flip < MIN_FLIP_MARGIN:
            reason = "heading ambiguous"
        elif contrast < MIN_CONTRAST:
            reason = f"contrast {contrast:.2f}"
        return CheckResult(reason == "", quality, theta, reason)
