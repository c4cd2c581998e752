"""The per-control-step log of a run, and its CSV form.

One row per control step, taken *before* the step's command is applied: the state at
time t, what the controller saw, and the command it gave in answer.
"""

from __future__ import annotations

import contextlib
import csv
import signal
import tempfile
import threading
from array import array
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any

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
    """Rows appended one control step at a time, with memory that does not grow with length.

    Rows wait in a short buffer (``chunk_rows``); each full buffer goes to an anonymous
    temporary file as float64 (and, after :meth:`stream_csv`, to the CSV file as text),
    so a long run holds at most one chunk in memory. :meth:`array` and :meth:`columns`
    read the rows back through a read-only memory map of that file: the values, and the
    metrics computed from them, are the same bits as if every row had stayed in memory.
    """

    def __init__(self, capacity: int = 0, chunk_rows: int = 4096) -> None:
        self.capacity = capacity
        self.chunk_rows = chunk_rows
        self._buffer: list[tuple[tuple[float, ...], int]] = []
        self._codes = array("B")
        self._driver_names: list[str] = []
        self._spill: IO[bytes] | None = None
        self._spilled = 0
        self._csv: IO[str] | None = None
        self._csv_path: Path | None = None
        self._csv_writer: Any = None
        self._extra_names: tuple[str, ...] = ()
        self._extra_labels: dict[str, str] = {}

    @property
    def width(self) -> int:
        """Values per row: ``COLUMNS`` and the controller's extra columns."""
        return len(COLUMNS) + len(self._extra_names)

    @property
    def extra_names(self) -> tuple[str, ...]:
        """The names of the controller's extra columns (after ``COLUMNS``, before ``driver``)."""
        return self._extra_names

    @property
    def extra_labels(self) -> dict[str, str]:
        """The extra columns' descriptions with units, where the controller gave them."""
        return dict(self._extra_labels)

    def set_extra_columns(self, names: Sequence[str], labels: Sequence[str] | None = None) -> None:
        """Declare a controller's extra columns and their descriptions, before any row."""
        if len(self):
            raise ValueError("extra log columns are declared before the first row")
        self._extra_names = tuple(names)
        self._extra_labels = dict(zip(self._extra_names, labels or (), strict=False))

    def append_extras(self, values: Sequence[float]) -> None:
        """Set the extra columns of the row appended last (NaN until this is called)."""
        if len(values) != len(self._extra_names):
            raise ValueError(
                f"expected {len(self._extra_names)} extra log values, got {len(values)}"
            )
        row, code = self._buffer[-1]
        self._buffer[-1] = ((*row[: len(COLUMNS)], *(float(v) for v in values)), code)

    def clear(self) -> None:
        """Drop every row (a memory map taken before stays valid: it keeps its own file)."""
        self._buffer.clear()
        self._codes = array("B")
        self._driver_names.clear()
        if self._spill is not None:
            self._spill.close()
        self._spill = None
        self._spilled = 0
        if self._csv is not None:
            self._csv.close()
            self._open_csv(self._csv_path)

    def append(self, row: tuple[float, ...], driver: str = "controller") -> None:
        """Add one row of ``COLUMNS`` values and who was driving.

        The row and its driver go in together (one list append), so a ``KeyboardInterrupt``
        between two statements here never leaves them out of step.
        """
        try:
            code = self._driver_names.index(driver)
        except ValueError:
            code = len(self._driver_names)
            self._driver_names.append(driver)
        if len(self._buffer) >= self.chunk_rows:  # before: the last row stays buffered
            self._flush()
        if self._extra_names:
            row = (*row, *(float("nan"),) * len(self._extra_names))
        self._buffer.append((row, code))

    def __len__(self) -> int:
        return self._spilled + len(self._buffer)

    @property
    def drivers(self) -> list[str]:
        """Who issued each row's command."""
        names = self._driver_names
        return [names[c] for c in self._codes] + [names[c] for _, c in self._buffer]

    @property
    def _rows(self) -> list[tuple[float, ...]]:
        """The buffered rows (not yet in the temporary file)."""
        return [row for row, _ in self._buffer]

    def _flush(self) -> None:
        """Move the buffered rows to the temporary file (and the streamed CSV).

        SIGINT and SIGTERM wait while it runs (they are blocked, then delivered), so an
        interrupt never leaves a chunk half written.
        """
        if not self._buffer:
            return
        with _signals_deferred():
            rows = self._rows
            if self._csv is not None:
                self._write_rows(self._csv_writer, rows, self._spilled)
                self._csv.flush()  # whole chunks on disk: an interrupted run keeps them
            if self._spill is None:
                self._spill = tempfile.TemporaryFile(prefix="skidsteer-log-")  # noqa: SIM115
            np.asarray(rows, dtype=np.float64).tofile(self._spill)
            self._spill.flush()
            self._codes.extend(c for _, c in self._buffer)
            self._spilled += len(self._buffer)
            self._buffer.clear()

    def array(self) -> NDArray[np.float64]:
        """The rows as an (n, width) array (a read-only memory map for long logs)."""
        if not len(self):
            return np.zeros((0, self.width))
        if self._spill is None:
            return np.asarray(self._rows, dtype=np.float64)
        self._flush()
        assert self._spill is not None
        return np.memmap(self._spill, dtype=np.float64, mode="r", shape=(self._spilled, self.width))

    def columns(self) -> dict[str, NDArray[np.float64]]:
        """Each column by name."""
        data = self.array()
        return {name: data[:, i] for i, name in enumerate((*COLUMN_NAMES, *self._extra_names))}

    def stream_csv(self, path: Path) -> None:
        """Write the log to ``path`` as it grows: the rows so far now, then each chunk.

        :meth:`write_csv` with the same path finishes the file.
        """
        self.close()
        self._open_csv(path)
        self._write_all(self._csv_writer, upto_buffer=False)

    def _open_csv(self, path: Path | None) -> None:
        if path is None:
            return
        self._csv_path = path
        self._csv = path.open("w", newline="", encoding="utf-8")
        self._csv_writer = csv.writer(self._csv)
        self._csv_writer.writerow([*COLUMN_NAMES, *self._extra_names, "driver"])

    def _write_rows(self, writer: Any, rows: Iterable[Sequence[float]], first: int) -> None:
        names, spilled = self._driver_names, self._spilled
        codes = self._codes
        for i, row in enumerate(rows, start=first):
            code = codes[i] if i < spilled else self._buffer[i - spilled][1]
            writer.writerow([*(repr(float(v)) for v in row), names[code]])

    def _write_all(self, writer: Any, upto_buffer: bool = True) -> None:
        """Every spilled row (in chunks), then (``upto_buffer``) the buffered ones."""
        if self._spill is not None and self._spilled:
            data = np.memmap(
                self._spill, dtype=np.float64, mode="r", shape=(self._spilled, self.width)
            )
            for first in range(0, self._spilled, self.chunk_rows):
                chunk = data[first : first + self.chunk_rows].tolist()
                self._write_rows(writer, chunk, first)
            del data
        if upto_buffer:
            self._write_rows(writer, self._rows, self._spilled)

    def write_csv(self, path: Path) -> None:
        """Write the log with a header row; floats in full ``repr`` precision.

        When the log was streamed to ``path`` (:meth:`stream_csv`), write its last rows
        and close it.
        """
        if self._csv is not None and self._csv_path == path:
            self._write_rows(self._csv_writer, self._rows, self._spilled)
            self._csv.close()
            self._csv = self._csv_writer = self._csv_path = None
            return
        with path.open("w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow([*COLUMN_NAMES, *self._extra_names, "driver"])
            self._write_all(writer)

    def close(self) -> None:
        """Stop streaming to the CSV file (its rows so far stay written)."""
        if self._csv is not None:
            self._write_rows(self._csv_writer, self._rows, self._spilled)
            self._csv.close()
        self._csv = self._csv_writer = self._csv_path = None


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Block SIGINT and SIGTERM for the block (main thread only); pending ones follow."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    deferred = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, deferred)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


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
