"""The failure message of a level run: the criteria that did not hold, with their figures.

>>> failed_criteria({"criteria": {"max_position_error_after_settle_m":
...     {"limit": 0.02, "value": 0.0321, "passed": False}}, "error": None})
['max position error after settle 3.2 cm > 2.0 cm']
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

CRITERIA: dict[str, tuple[str, str, float]] = {
    "max_position_error_after_settle_m": ("max position error after settle", "cm", 100.0),
    "rms_position_error_m": ("rms position error", "cm", 100.0),
    "max_heading_error_after_settle_deg": ("max heading error after settle", "deg", 1.0),
}
"""A summary criterion's key -> (words, display unit, factor from the key's unit to it)."""


def _pair(value: float, limit: float) -> tuple[str, str]:
    """``value`` and ``limit`` with the fewest decimals (1 to 4) that tell them apart.

    >>> _pair(3.21, 2.0), _pair(2.004, 2.0)
    (('3.2', '2.0'), ('2.004', '2.000'))
    """
    for digits in range(1, 5):
        a, b = f"{value:.{digits}f}", f"{limit:.{digits}f}"
        if a != b:
            break
    return a, b


def describe_criterion(name: str, limit: float, value: float | None) -> str:
    """One failed criterion in words, e.g. ``rms position error 3.2 cm > 2.0 cm``."""
    words, unit, factor = CRITERIA.get(name, (name.replace("_", " "), "", 1.0))
    suffix = f" {unit}" if unit else ""
    if value is None:
        return f"{words}: no value (no samples to measure it on), limit {limit * factor:g}{suffix}"
    shown, bound = _pair(value * factor, limit * factor)
    return f"{words} {shown}{suffix} > {bound}{suffix}"


def failed_criteria(summary: Mapping[str, Any]) -> list[str]:
    """Why a run did not pass, one line per reason (the runner's ``result.summary``)."""
    lines: list[str] = []
    if summary.get("error"):
        lines.append(f"the run stopped early: {summary['error']}")
    for name, c in summary.get("criteria", {}).items():
        if not c.get("passed"):
            lines.append(describe_criterion(name, float(c["limit"]), c.get("value")))
    if not lines:
        lines.append("the run did not pass (no criterion reported a failure)")
    return lines
