"""Tracking metrics of a run and the level's pass criteria.

The position error is the distance between the *true* pose and the reference,
sqrt(e1^2 + e2^2) with e from eq. (6); the heading error is e3 wrapped to [-pi, pi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sandbox.world.level import Criteria


@dataclass(frozen=True, slots=True)
class CriterionResult:
    """One pass criterion: its limit, the measured value and whether it holds."""

    name: str
    limit: float
    value: float | None
    passed: bool


def _max(values: NDArray[np.float64]) -> float | None:
    return float(np.max(values)) if values.size else None


def _rms(values: NDArray[np.float64]) -> float | None:
    return float(np.sqrt(np.mean(values**2))) if values.size else None


def settle_time(t: NDArray[np.float64], error: NDArray[np.float64], band: float) -> float | None:
    """The time after which ``error`` stays within ``band`` for good; None if it never does.

    >>> settle_time(np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.3, 0.01, 0.2, 0.01]), 0.05)
    3.0
    """
    outside = np.flatnonzero(error > band)
    if outside.size == 0:
        return float(t[0]) if t.size else None
    last = int(outside[-1])
    return float(t[last + 1]) if last + 1 < t.size else None


def chattering(t: NDArray[np.float64], wheel_cmd: NDArray[np.float64]) -> float:
    """Total variation of a wheel command per second [rad/s per s]."""
    if t.size < 2:
        return 0.0
    return float(np.sum(np.abs(np.diff(wheel_cmd))) / (t[-1] - t[0]))


def tracking_metrics(columns: dict[str, NDArray[np.float64]], criteria: Criteria) -> dict[str, Any]:
    """The summary's error figures from a run's log columns."""
    t = columns["t"]
    pos = np.hypot(columns["e1"], columns["e2"])
    head = np.abs(columns["e3"])
    after = t >= criteria.settle_after_s
    est_err = np.hypot(columns["x_est"] - columns["x"], columns["y_est"] - columns["y"])
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    effort = float(np.mean(columns["wl_cmd"] ** 2 + columns["wr_cmd"] ** 2)) if t.size else None
    return {
        "max_position_error_m": _max(pos),
        "rms_position_error_m": _rms(pos),
        "max_position_error_after_settle_m": _max(pos[after]),
        "rms_position_error_after_settle_m": _rms(pos[after]),
        "max_heading_error_rad": _max(head),
        "rms_heading_error_rad": _rms(head),
        "max_heading_error_after_settle_rad": _max(head[after]),
        "final_position_error_m": float(pos[-1]) if pos.size else None,
        "settle_time_s": settle_time(t, pos, criteria.settle_band_m),
        "settle_after_s": criteria.settle_after_s,
        "settle_band_m": criteria.settle_band_m,
        "max_estimate_error_m": _max(est_err),
        "control_effort_rad2ps2": effort,
        "chattering_radps2": (
            0.5 * (chattering(t, columns["wl_cmd"]) + chattering(t, columns["wr_cmd"]))
            if dt
            else 0.0
        ),
    }


def estimate_metrics(columns: dict[str, NDArray[np.float64]]) -> dict[str, Any]:
    """How far the sensor's estimate was from the truth (for the vision sensor)."""
    pos = np.hypot(columns["x_est"] - columns["x"], columns["y_est"] - columns["y"])
    head = np.abs((columns["theta_est"] - columns["theta"] + np.pi) % (2 * np.pi) - np.pi)
    return {
        "max_vision_position_error_m": _max(pos),
        "rms_vision_position_error_m": _rms(pos),
        "rms_vision_heading_error_rad": _rms(head),
    }


def check_criteria(metrics: dict[str, Any], criteria: Criteria) -> list[CriterionResult]:
    """Evaluate every criterion the level sets (an unset one is not listed)."""
    checks: list[tuple[str, float | None, Any]] = [
        (
            "max_position_error_after_settle_m",
            criteria.max_position_error_after_settle_m,
            metrics["max_position_error_after_settle_m"],
        ),
        (
            "rms_position_error_m",
            criteria.max_rms_position_error_m,
            metrics["rms_position_error_m"],
        ),
        (
            "max_heading_error_after_settle_deg",
            criteria.max_heading_error_after_settle_deg,
            None
            if metrics["max_heading_error_after_settle_rad"] is None
            else math.degrees(metrics["max_heading_error_after_settle_rad"]),
        ),
    ]
    results = []
    for name, limit, value in checks:
        if limit is None:
            continue
        ok = value is not None and math.isfinite(value) and value <= limit
        results.append(CriterionResult(name, limit, value, ok))
    return results
