"""Find the rocket plate in a frame and turn it into an arena pose (the paper's section V).

The pipeline:

1. Threshold on the plate's colour: the score is the plate's strongest BGR channel minus
   its weakest (R - B for the default orange plate), near zero on the grey floor and the
   neutral robot; the threshold is half the brightest score found, so it follows the
   lighting. The plate is present when the peak score clears a presence threshold:
   0.35 x the configured contrast, or (``adaptive_threshold``) the region's median score
   plus the larger of 8 noise sigmas (the 84th percentile less the median) and 8 % of
   the configured contrast, but never above the fixed threshold, so that a dim frame
   still detects and a very noisy one is left to the plate checks.
2. The largest contour (``cv2.findContours``); too small: not detected.
3. Centroid from ``cv2.moments`` of the filled contour: cx = m10/m00, cy = m01/m00.
4. Heading from the contour point farthest from the centroid (the nose). With
   ``heading_method="axis"`` the heading is the plate's principal axis from the central
   second moments, 1/2 atan2(2 mu11, mu20 - mu02), with its pi ambiguity settled by the
   farthest point; the pixel-quantised farthest point alone is noisier.
5. Undistort the points (``cv2.undistortPoints`` with the calibration's K and
   coefficients, or none when uncalibrated) and intersect their rays with the plate's
   plane (z = plate height) using the calibrated or nominal extrinsics: metres. The
   heading is measured in the arena plane, from the mapped centroid to the mapped nose;
   for a camera looking straight down this is atan2(-(v_nose - v_c), u_nose - u_c), the
   image's v axis pointing down. The second moments are carried to the arena plane by
   the local Jacobian of the pixel-to-plane map, Sigma_w = J Sigma_px J^T.
6. Unwrap incrementally: add the wrapped difference to the last value.

The search runs in a region of interest around the last detection; when the plate is not
found there (or touches the region's edge), the whole frame is searched. A plate cut by
the image's edge is not detected (its centroid would be wrong); with ``plate_checks`` it
is reported, flagged invalid, and every detection is checked against the plate's known
outline (``plate_check``): ``valid`` and ``quality`` say how far to trust it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.vision.camera import UNDISTORT_CRITERIA, CameraModel, CameraSpec
from sandbox.sensing.vision.effects import SensorFrame, frame_pixels
from sandbox.sensing.vision.plate_check import PlateCheck
from sandbox.sensing.vision.shapes import Image, polygon_centroid, rocket_plate
from sandbox.world.robot import RobotSpec
from sandbox.world.types import wrap_angle

_JACOBIAN_STEP_PX = 0.5


@dataclass(frozen=True, slots=True)
class Detection:
    """One detected plate.

    Attributes:
        x_m: plate centroid, world x [m].
        y_m: plate centroid, world y [m].
        theta_rad: heading, wrapped to [-pi, pi) [rad].
        u_px: centroid, image column [px].
        v_px: centroid, image row (down) [px].
        area_px: plate area in the image [px^2].
        full_search: the plate was found by searching the whole frame.
        valid: the plate checks passed (always True without ``plate_checks``).
        quality: agreement with the plate's projected outline, IoU [0-1] (1 unchecked).
        reason: why the detection is not valid ("" when it is).
    """

    x_m: float
    y_m: float
    theta_rad: float
    u_px: float
    v_px: float
    area_px: float
    full_search: bool
    valid: bool = True
    quality: float = 1.0
    reason: str = ""


class HeadingUnwrapper:
    """Unwrap a heading from [-pi, pi) to (-inf, inf) incrementally.

    >>> unwrap = HeadingUnwrapper(3.0)
    >>> round(unwrap.update(-3.0), 4)   # crossed +pi: 3.0 + (2 pi - 6.0)
    3.2832

    Args:
        initial: the unwrapped heading to continue from [rad].
    """

    def __init__(self, initial: float = 0.0) -> None:
        self.value = initial

    def reset(self, initial: float) -> None:
        """Continue from ``initial`` [rad]."""
        self.value = initial

    def update(self, wrapped: float) -> float:
        """Add the wrapped difference between ``wrapped`` and the last value [rad]."""
        self.value += wrap_angle(wrapped - self.value)
        return self.value


class PlateDetector:
    """Detect the rocket plate and map it to the arena.

    Args:
        model: the camera model used to map pixels to metres (a calibration's, or the
            nominal model without distortion when uncalibrated).
        spec: the camera spec (plate colour and height, heading method).
        robot: the robot (sets the plate's expected size).
        roi_margin_px: extra search margin around the plate's expected radius [px].
    """

    def __init__(
        self,
        model: CameraModel,
        spec: CameraSpec,
        robot: RobotSpec,
        roi_margin_px: int = 12,
    ) -> None:
        self.model = model
        self.plate_height_m = spec.plate_height_m
        self.heading_method = spec.heading_method
        colour = spec.plate_bgr
        self._hi = int(np.argmax(colour))
        self._lo = int(np.argmin(colour))
        contrast = colour[self._hi] - colour[self._lo]
        self._min_score = 0.35 * contrast  # below this peak score: no plate in the region
        # Moment weights: the score within one pixel of the thresholded plate (its partly
        # covered rim), less a floor of 4 % of the peak (~10 grey levels) that cuts noise.
        self._weight_floor = 0.04
        self._kernel = np.ones((3, 3), np.uint8)
        scale = model.camera_matrix[0, 0] / (model.position[2] - spec.plate_height_m)
        plate = rocket_plate(robot)
        area_m2 = abs(polygon_centroid(plate)[0])
        radius_m = float(np.max(np.hypot(plate[:, 0], plate[:, 1])))
        self.expected_area_px = area_m2 * scale * scale
        self._min_area = 0.3 * self.expected_area_px
        self._half = math.ceil(1.3 * radius_m * scale) + roi_margin_px
        self._checks = PlateCheck(model, plate, spec.plate_height_m) if spec.plate_checks else None
        if self._checks is not None:
            # The window follows the plate's predicted position (constant image velocity):
            # a smaller margin does, which is less to make and read.
            self._half = math.ceil(1.3 * radius_m * scale) + max(roi_margin_px // 2, 4)
        self._prev: tuple[float, float] | None = None
        self._width, self._height = model.width, model.height
        self._last: tuple[float, float] | None = None
        self._pixels = np.zeros((6, 1, 2))
        self._rt = np.ascontiguousarray(model.rotation.T)
        self._centre = model.position
        self._contrast = contrast
        self._adaptive = spec.adaptive_threshold

    def _to_plane(self, pixels: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pixels (N, 1, 2) to world (x, y) (N, 2) [m] on the plate's plane."""
        model = self.model
        norm = cv2.undistortPoints(
            pixels, model.camera_matrix, model.dist_coeffs, None, None, None, UNDISTORT_CRITERIA
        ).reshape(-1, 2)
        rt, c = self._rt, self._centre
        d = norm @ rt[:, :2].T + rt[:, 2]
        lam = (self.plate_height_m - c[2]) / d[:, 2:3]
        result: NDArray[np.float64] = c[:2] + lam * d[:, :2]
        return result

    def reset(self) -> None:
        """Forget the last position (the next search covers the whole frame)."""
        self._last = None
        self._prev = None

    def detect(self, frame: Image | SensorFrame) -> Detection | None:
        """Find the plate in ``frame`` (H, W, 3) BGR; None when it is not seen."""
        if self._last is not None:
            u, v = self._last
            if self._checks is not None and self._prev is not None:
                u, v = 2.0 * u - self._prev[0], 2.0 * v - self._prev[1]
            x0 = max(int(u) - self._half, 0)
            y0 = max(int(v) - self._half, 0)
            x1 = min(int(u) + self._half + 1, self._width)
            y1 = min(int(v) + self._half + 1, self._height)
            if x0 < x1 and y0 < y1:
                found = self._search(frame, x0, y0, x1, y1, full=False)
                if (isinstance(found, Detection) and found.valid) or found is None:
                    return self._finish(found)
        found = self._search(frame, 0, 0, frame.shape[1], frame.shape[0], full=True)
        return self._finish(found)

    def _finish(self, found: Detection | bool | None) -> Detection | None:
        if isinstance(found, Detection):
            self._prev = self._last if found.valid else None
            self._last = (found.u_px, found.v_px)
            return found
        self._last = None
        self._prev = None
        return None

    def presence_threshold(self, score: NDArray[np.uint8]) -> float:
        """The peak score above which a plate is present in ``score`` [grey levels]."""
        if not self._adaptive:
            return self._min_score
        sample = score if score.size <= 40000 else score[::4, ::4]
        hist = cv2.calcHist([np.ascontiguousarray(sample)], [0], None, [256], [0, 256]).ravel()
        cdf = np.cumsum(hist)
        median, p84 = np.searchsorted(cdf, (0.5 * cdf[-1], 0.84 * cdf[-1]))
        sigma = max(float(p84 - median), 0.5)  # the plate is a few % of the pixels at most
        adaptive = float(median) + max(8.0 * sigma, 0.08 * self._contrast)
        return min(adaptive, self._min_score)  # never stricter than the fixed threshold

    def _search(
        self, frame: Image | SensorFrame, x0: int, y0: int, x1: int, y1: int, full: bool
    ) -> Detection | bool | None:
        """Detect in frame[y0:y1, x0:x1]; False: retry on the whole frame."""
        roi = frame_pixels(frame, x0, y0, x1, y1)
        score: Image = np.asarray(
            cv2.subtract(cv2.extractChannel(roi, self._hi), cv2.extractChannel(roi, self._lo)),
            dtype=np.uint8,
        )
        peak = cv2.minMaxLoc(score)[1]
        if peak < self.presence_threshold(score):
            return None if full else False
        mask = cv2.threshold(score, 0.5 * peak, 255, cv2.THRESH_BINARY)[1]
        contours = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0]
        if len(contours) == 1:
            contour = contours[0]
            area = cv2.contourArea(contour)
        else:
            areas = [cv2.contourArea(c) for c in contours]
            best = int(np.argmax(areas))
            contour, area = contours[best], areas[best]
        if area < self._min_area:
            return None if full else False
        bx, by, bw, bh = cv2.boundingRect(contour)
        cut = bx == 0 or by == 0 or bx + bw >= x1 - x0 or by + bh >= y1 - y0
        if self._checks is not None:
            # Within 2 px of the image's edge: the plate's thin nose may be past it.
            ax0, ay0, e = bx + x0, by + y0, 2
            at_image_edge = (
                ax0 <= e or ay0 <= e or ax0 + bw >= self._width - e or ay0 + bh >= self._height - e
            )
            if cut and not full and not at_image_edge:
                return False
            cut = at_image_edge
        elif cut:
            # Cut by the region's edge: search the whole frame; cut by the image's edge,
            # the plate is partly out of view and its centroid would be wrong.
            return None if full else False
        # Coverage-weighted moments over the contour's box grown by a pixel: the plate's
        # partly covered edge pixels carry its sub-pixel position.
        bx0, by0 = max(bx - 1, 0), max(by - 1, 0)
        bx1, by1 = min(bx + bw + 1, x1 - x0), min(by + bh + 1, y1 - y0)
        near = cv2.dilate(mask[by0:by1, bx0:bx1], self._kernel)
        weights = cv2.bitwise_and(score[by0:by1, bx0:bx1], near)
        weights = cv2.threshold(weights, self._weight_floor * peak, 0, cv2.THRESH_TOZERO)[1]
        m = cv2.moments(weights)
        m00 = m["m00"]
        u_c = m["m10"] / m00 + bx0 + x0
        v_c = m["m01"] / m00 + by0 + y0
        pts = contour.reshape(-1, 2)
        du = pts[:, 0] - (u_c - x0)
        dv = pts[:, 1] - (v_c - y0)
        tip = int((du * du + dv * dv).argmax())
        h = _JACOBIAN_STEP_PX
        pixels = self._pixels
        pixels[:, 0, 0] = u_c
        pixels[:, 0, 1] = v_c
        pixels[1, 0, 0] += h
        pixels[2, 0, 0] -= h
        pixels[3, 0, 1] += h
        pixels[4, 0, 1] -= h
        pixels[5, 0, 0] = pts[tip, 0] + x0
        pixels[5, 0, 1] = pts[tip, 1] + y0
        world = self._to_plane(pixels)
        xc, yc = float(world[0, 0]), float(world[0, 1])
        nose = math.atan2(float(world[5, 1]) - yc, float(world[5, 0]) - xc)
        if self.heading_method == "farthest":
            theta = nose
        else:
            # Sigma_w = J Sigma_px J^T with J the pixel-to-plane Jacobian at the centroid.
            k = 1.0 / (2.0 * h)
            j00, j10 = (world[1] - world[2]) * k
            j01, j11 = (world[3] - world[4]) * k
            s20, s11, s02 = m["mu20"] / m00, m["mu11"] / m00, m["mu02"] / m00
            a0, a1 = j00 * s20 + j01 * s11, j00 * s11 + j01 * s02
            b0, b1 = j10 * s20 + j11 * s11, j10 * s11 + j11 * s02
            sxx = a0 * j00 + a1 * j01
            sxy = a0 * j10 + a1 * j11
            syy = b0 * j10 + b1 * j11
            axis = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
            theta = axis if abs(wrap_angle(axis - nose)) <= 0.5 * math.pi else axis + math.pi
        area_px = float(m00) / peak
        if self._checks is None:
            return Detection(xc, yc, wrap_angle(theta), float(u_c), float(v_c), area_px, full)
        # The blob alone, in its box grown by a margin, against the plate's outline.
        g = 8
        wx0, wy0 = bx + x0 - g, by + y0 - g
        blob = np.zeros((bh + 2 * g, bw + 2 * g), np.uint8)
        cv2.drawContours(blob, [contour], 0, 255, cv2.FILLED, offset=(-bx + g, -by + g))
        inside = cv2.mean(score, mask=mask)[0] if len(contours) == 1 else peak
        blob_px = float(cv2.countNonZero(blob))
        result = self._checks.check(blob, (wx0, wy0), (xc, yc, theta), blob_px, inside / peak)
        reason = "cut by the image edge" if cut else result.reason
        return Detection(
            xc,
            yc,
            wrap_angle(result.theta_rad),
            float(u_c),
            float(v_c),
            area_px,
            full,
            valid=not cut and result.valid,
            quality=result.quality,
            reason=reason,
        )


def annotate(
    frame: Image, detection: Detection | None, model: CameraModel, plate_height_m: float
) -> Image:
    """A copy of ``frame`` with the detection drawn: centroid cross and a 10 cm heading arrow.

    Args:
        frame: (H, W, 3) BGR frame.
        detection: the detection, or None (then "not detected" is written).
        model: the camera model the detection was mapped with (to draw the arrow).
        plate_height_m: the plate's height [m].
    """
    out = frame.copy()
    if detection is None:
        cv2.putText(out, "not detected", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1)
        return out
    tip = np.array(
        [
            [
                detection.x_m + 0.1 * math.cos(detection.theta_rad),
                detection.y_m + 0.1 * math.sin(detection.theta_rad),
                plate_height_m,
            ]
        ]
    )
    u, v = (round(c) for c in model.project(tip)[0])
    centre = (round(detection.u_px), round(detection.v_px))
    cv2.arrowedLine(out, centre, (u, v), (255, 255, 0), 1, cv2.LINE_AA, tipLength=0.25)
    cv2.drawMarker(out, centre, (255, 0, 255), cv2.MARKER_CROSS, 9, 1)
    return out
