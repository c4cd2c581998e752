"""Regression baselines: the error figures of a set of runs, and how a new run compares.

A baseline is a folder holding ``baseline.json``::

    {"format": 1,
     "runs": {"paper-line|smc1|physics|0": {"level": "paper-line", "controller": "smc1",
              "backend": "physics", "seed": 0, "level_file": "levels/paper-line.toml",
              "set": [], "passed": true,
              "figures": {"max_position_error_after_settle_m": 0.0123, ...}}}}

A run is keyed by level name, controller label, backend and seed: the four things that fix
its outcome (with the level's contents and any ``--set`` overrides, recorded beside). The
simulation is deterministic, so a run repeated on the same code gives the same figures bit
for bit and a tolerance of 0 is an exact comparison; a tolerance (``10%``) leaves room for
intended changes. Every figure is an error (smaller is better): a figure is *worse* when
``new > old * (1 + tolerance)`` and *better* when ``new < old * (1 - tolerance)``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sandbox.world.errors import SandboxError

BASELINE_FILE = "baseline.json"
"""The file a baseline folder holds."""

FORMAT = 1
"""The version of the baseline file's layout."""

FIGURES: dict[str, tuple[str, str, float]] = {
    "max_position_error_after_settle_m": ("max position error after settle", "cm", 100.0),
    "rms_position_error_m": ("rms position error", "cm", 100.0),
    "max_heading_error_after_settle_rad": (
        "max heading error after settle",
        "deg",
        180.0 / math.pi,
    ),
    "rms_heading_error_rad": ("rms heading error", "deg", 180.0 / math.pi),
}
"""The summary figures a baseline records: key -> (words, display unit, factor to it)."""


class BaselineError(SandboxError):
    """A baseline folder or file is missing or invalid, or a tolerance is malformed."""


def run_key(level: str, controller: str, backend: str, seed: int) -> str:
    """The key of a run in a baseline.

    >>> run_key("paper-line", "smc1", "physics", 0)
    'paper-line|smc1|physics|0'
    """
    return f"{level}|{controller}|{backend}|{seed}"


def parse_tolerance(text: str, option: str = "--skidsteer-tolerance") -> float:
    """A tolerance as a fraction: ``10%`` or ``0.1`` give 0.1 [-].

    >>> parse_tolerance("10%"), parse_tolerance("0.25"), parse_tolerance("0")
    (0.1, 0.25, 0.0)
    """
    raw = text.strip()
    percent = raw.endswith("%")
    try:
        value = float(raw.removesuffix("%"))
    except ValueError:
        raise BaselineError(
            f"{option} {text!r}: expected a percentage (10%) or a fraction (0.1)"
        ) from None
    if percent:
        value /= 100.0
    if not math.isfinite(value) or value < 0:
        raise BaselineError(f"{option} {text!r}: expected a tolerance >= 0")
    return value


def figures_of(summary: Mapping[str, Any]) -> dict[str, float | None]:
    """The recorded figures of a run's summary (None where the run has no value)."""
    out: dict[str, float | None] = {}
    for key in FIGURES:
        value = summary.get(key)
        out[key] = float(value) if isinstance(value, int | float) else None
    return out


def baseline_entry(
    summary: Mapping[str, Any], controller: str, passed: bool, overrides: Iterable[str]
) -> dict[str, Any]:
    """The baseline record of one run (``summary`` is the runner's ``result.summary``)."""
    return {
        "level": summary["level"],
        "level_file": summary.get("level_file"),
        "controller": controller,
        "backend": summary["backend"],
        "seed": summary["seed"],
        "set": list(overrides),
        "passed": passed,
        "figures": figures_of(summary),
    }


def load_baseline(folder: Path) -> dict[str, dict[str, Any]]:
    """The runs a baseline folder records, by key.

    Raises:
        BaselineError: the file is missing, unreadable, or not a baseline.
    """
    path = folder / BASELINE_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BaselineError(
            f"{path}: no baseline here (record one with `skidsteer baseline save {folder}`)"
        ) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BaselineError(f"{path}: cannot read the baseline: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise BaselineError(f"{path}: format: expected {FORMAT}")
    runs = data.get("runs")
    if not isinstance(runs, dict):
        raise BaselineError(f"{path}: runs: expected a table of runs")
    return runs


def save_baseline(folder: Path, entries: Mapping[str, dict[str, Any]]) -> Path:
    """Record ``entries`` in ``folder``'s baseline, keeping the runs it already holds.

    A run recorded again replaces its old entry. Returns the file written.
    """
    path = folder / BASELINE_FILE
    runs = load_baseline(folder) if path.is_file() else {}
    runs.update(entries)
    folder.mkdir(parents=True, exist_ok=True)
    data = {"format": FORMAT, "runs": {key: runs[key] for key in sorted(runs)}}
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return path


@dataclass(frozen=True, slots=True)
class FigureChange:
    """One figure of a run against its baseline value."""

    key: str
    old: float
    new: float | None

    @property
    def words(self) -> str:
        """What the figure is, in words."""
        return FIGURES[self.key][0]

    def describe(self) -> str:
        """E.g. ``rms position error 2.31 cm, baseline 2.00 cm (+15.5%)``."""
        _, unit, factor = FIGURES[self.key]
        if self.new is None:
            return f"{self.words}: no value, baseline {self.old * factor:.3g} {unit}"
        change = f" ({100 * (self.new - self.old) / self.old:+.1f}%)" if self.old else ""
        return (
            f"{self.words} {self.new * factor:.3g} {unit}, "
            f"baseline {self.old * factor:.3g} {unit}{change}"
        )


def compare_figures(
    old: Mapping[str, float | None], new: Mapping[str, float | None], tolerance: float
) -> tuple[list[FigureChange], list[FigureChange]]:
    """The figures that got worse beyond ``tolerance``, and those that got better.

    A figure the baseline has no value for is not compared; one the baseline has and the
    new run lacks (the run stopped before the settle time, say) is worse.

    >>> worse, better = compare_figures({"rms_position_error_m": 0.02},
    ...                                 {"rms_position_error_m": 0.023}, 0.10)
    >>> [c.describe() for c in worse], better
    (['rms position error 2.3 cm, baseline 2 cm (+15.0%)'], [])
    """
    worse: list[FigureChange] = []
    better: list[FigureChange] = []
    for key in FIGURES:
        before = old.get(key)
        if before is None:
            continue
        after = new.get(key)
        if after is None or not math.isfinite(after) or after > before * (1 + tolerance):
            worse.append(FigureChange(key, before, after))
        elif after < before * (1 - tolerance):
            better.append(FigureChange(key, before, after))
    return worse, better
