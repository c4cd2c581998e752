"""The plugin's settings, kept on the pytest config; light to import (no simulation).

pytest imports the plugin in every session of an environment where the package is
installed, so :mod:`sandbox.testing.plugin` imports only this module at load time and the
simulation only once ``--skidsteer-levels`` switches the plugin on.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from sandbox.testing.runs import PlotsWhen

IMPROVED = "skidsteer_improved"
"""``user_properties`` name of a figure that improved on the baseline (JUnit property)."""

NO_BASELINE = "skidsteer_no_baseline"
"""``user_properties`` name of a run the baseline does not record."""

RUN_DIR = "skidsteer_run_dir"
"""``user_properties`` name of the run's folder."""


@dataclass(frozen=True, slots=True)
class Settings:
    """The plugin's options, checked.

    Attributes:
        levels: the level files to collect (resolved paths).
        controller: the controller spec, or None for each level's own.
        backend: ``physics`` or ``kinematic``.
        seeds: run seeds 0..seeds-1, or None for each level's own seed.
        overrides: ``--skidsteer-set`` items, applied to every level.
        out_dir: where run folders go (``failed/`` and ``passed/``), or None for tmp dirs.
        plots: which runs get plots.
        baseline: the baseline's runs by key, or None.
        tolerance: how much worse than the baseline a figure may get [-].
    """

    levels: frozenset[Path]
    controller: str | None
    backend: str
    seeds: int | None
    overrides: tuple[str, ...]
    out_dir: Path | None
    plots: PlotsWhen
    baseline: dict[str, dict[str, Any]] | None
    tolerance: float


SETTINGS = pytest.StashKey[Settings]()
"""Where the plugin keeps its settings on the pytest config (absent: the plugin is off)."""
