"""The per-control-step log of a run, and its CSV form.

One row per control step, taken *before* the step's command is applied: the state at
time t, what the controller saw, and the command it gave in answer.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sandbox.sensing.pose import SensorReading

COLUMNS: tuple[tuple[str, str], ...] = (
    ("t", "time [s]"),
    ("x", "true x [m]"),
    ("y", "true y [m]"),
    ("theta", "true heading, unwrapped [rad]"),
    ("x_est", "estimated x the controller saw [m]"),
    ("y_est", "estimated y [m]"),
    ("theta_est", "estimated heading [rad]"),
    ("pose_fresh", "1 when the estimate is a new measurement, 0 when held"),
    ("detected", "1 when the sensor found the robot, 0 when the estimate is held for lack of it"),
    ("x_ref", "reference x [m]"),
    ("y_ref", "reference y [m]"),
    ("theta_ref", "reference heading, unwrapped [rad]"),
    ("e1", "along-track error of the true pose, eq. (6) [m]"),
    ("e2", "cross-track error of the true pose, eq. (6) [m]"),
    ("e3", "heading error of the true pose, wrapped to [-pi, pi) [rad]"),
    ("wl_cmd", "commanded left wheel speed after saturation [rad/s]"),
    ("wr_cmd", "commanded right wheel speed after saturation [rad/s]"),
    ("wl", "actual left wheel speed [rad/s]"),
    ("wr", "actual right wheel speed [rad/s]"),
    ("u", "true surge velocity [m/s]"),
    ("v", "true sway velocity [m/s]"),
    ("r", "true yaw rate [rad/s]"),
    ("contacts", "physics steps so far with the robot touching a wall or rock"),
    ("valid", "1 when the last measurement passed the sensor's checks, 0 when it was rejected"),
    ("quality", "the sensor's confidence in the last measurement [0-1]"),
    ("sd_x", "standard deviation of the estimate's x (filter) [m]; 0 without a filter"),
    ("sd_y", "standard deviation of the estimate's y [m]"),
    ("sd_theta", "standard deviation of the estimate's heading [rad]"),
    ("innov_x", "innovation x of a measurement fused or gated at this step [m]; 0: none"),
    ("innov_y", "innovation y [m]"),
    ("innov_theta", "innovation heading [rad]"),
    ("nis", "squared Mahalanobis distance of that innovation [-]; 0: none"),
    ("accepted", "1 when a measurement was fused into the estimate at this step"),
)
"""Numeric log columns and their meaning; ``driver`` (text) follows them in the CSV."""

COLUMN_NAMES = tuple(name for name, _ in COLUMNS)


def reading_columns(reading: SensorReading) -> tuple[float, ...]:
    """The last ten columns (``valid`` to ``accepted``) from a sensor reading."""
    return (
        float(reading.valid),
        reading.quality,
        *reading.std,
        *reading.innovation,
        reading.nis,
        float(reading.accepted),
    )


class RunLog:
    """Rows appended one control step at a time (a list, turned into arrays on demand)."""

    def __init__(self, capacity: int = 0) -> None:
        self.capacity = capacity
        self._rows: list[tuple[float, ...]] = []
        self._drivers: list[str] = []

    def clear(self) -> None:
        """Drop every row."""
        self._rows.clear()
        self._drivers.clear()

    def append(self, row: tuple[float, ...], driver: str = "controller") -> None:
        """Add one row of ``COLUMNS`` values and who was driving."""
        self._rows.append(row)
        self._drivers.append(driver)

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def drivers(self) -> list[str]:
        """Who issued each row's command."""
        return list(self._drivers)

    def array(self) -> NDArray[np.float64]:
        """The rows as an (n, len(COLUMNS)) array."""
        if not self._rows:
            return np.zeros((0, len(COLUMNS)))
        return np.asarray(self._rows, dtype=np.float64)

    def columns(self) -> dict[str, NDArray[np.float64]]:
        """Each column by name."""
        data = self.array()
        return {name: data[:, i] for i, name in enumerate(COLUMN_NAMES)}

    def write_csv(self, path: Path) -> None:
        """Write the log with a header row; floats in full ``repr`` precision."""
        with path.open("w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow([*COLUMN_NAMES, "driver"])
            for row, driver in zip(self._rows, self._drivers, strict=True):
                writer.writerow([*(repr(float(v)) for v in row), driver])


def read_csv(path: Path) -> tuple[dict[str, NDArray[np.float64]], list[str]]:
    """Read a log written by :meth:`RunLog.write_csv`: numeric columns and drivers."""
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        rows = list(reader)
    drivers = [row[-1] for row in rows]
    data = np.array([[float(v) for v in row[:-1]] for row in rows], dtype=np.float64)
    data = data.reshape(len(rows), len(header) - 1)
    return {name: data[:, i] for i, name in enumerate(header[:-1])}, drivers
