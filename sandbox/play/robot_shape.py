"""The robot's drawn shape in its body frame: chassis, tracks, plate, heading mark, treads."""

from __future__ import annotations

import numpy as np

from sandbox.outputs.plots import robot_outline
from sandbox.play.view import TREADS_PER_TRACK, FloatArray
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Pose


class RobotShape:
    """The robot's outline in its body frame (x forward, y left) [m], built once."""

    def __init__(self, spec: RobotSpec) -> None:
        length, width, gauge = spec.length_m, spec.width_m, spec.track_gauge_m
        track_w = min(max(width - gauge, 0.2 * width), 0.45 * width)  # visible at any scale
        self.track_length = 0.96 * length
        self.track_half_width = 0.5 * track_w
        self.gauge = gauge
        half_l = 0.5 * self.track_length
        parts: list[list[tuple[float, float]]] = [
            robot_outline(Pose(0.0, 0.0, 0.0), length, width),  # chassis, nose first
        ]
        for side in (1.0, -1.0):  # left, right track
            yc = side * 0.5 * gauge
            y0, y1 = yc - self.track_half_width, yc + self.track_half_width
            parts.append([(half_l, y0), (half_l, y1), (-half_l, y1), (-half_l, y0)])
        plate_l, plate_w = 0.62 * length, max(gauge - track_w, 0.3 * width)
        px0, px1 = -0.5 * plate_l, 0.5 * plate_l
        py = 0.5 * plate_w
        parts.append([(px1, -py), (px1, py), (px0, py), (px0, -py)])  # plate
        parts.append(
            [
                (px1 - 0.05 * length, 0.0),
                (px1 - 0.22 * length, 0.35 * plate_w),
                (px1 - 0.22 * length, -0.35 * plate_w),
            ]
        )  # heading mark on the plate
        self.slices: list[slice] = []
        start = 0
        for part in parts:
            self.slices.append(slice(start, start + len(part)))
            start += len(part)
        self.points = np.array([p for part in parts for p in part], dtype=np.float64)
        self._tread_index = np.arange(TREADS_PER_TRACK, dtype=np.float64)

    def treads(self, phase_m: tuple[float, float]) -> FloatArray:
        """Tread mark end points in the body frame, (2 * 2 * TREADS_PER_TRACK, 2) [m]."""
        length = self.track_length
        pitch = length / TREADS_PER_TRACK
        rows = []
        for side, phase in ((1.0, phase_m[0]), (-1.0, phase_m[1])):
            x = (self._tread_index * pitch + phase % pitch) % length - 0.5 * length
            yc = side * 0.5 * self.gauge
            inner = np.column_stack((x, np.full_like(x, yc - 0.8 * self.track_half_width)))
            outer = np.column_stack((x, np.full_like(x, yc + 0.8 * self.track_half_width)))
            rows.append(np.stack((inner, outer), axis=1).reshape(-1, 2))
        return np.concatenate(rows)
