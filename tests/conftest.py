"""Shared fixtures. Tests run headless."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parent.parent
LEVELS = ROOT / "levels"

BASE_LEVEL: dict[str, Any] = {
    "name": "test",
    "start": {"x_m": 0.5, "y_m": 0.5, "theta_deg": 0.0},
    "trajectory": {"kind": "line", "start_m": [0.5, 0.5], "heading_deg": 0.0, "speed_mps": 0.1},
    "timing": {"duration_s": 5.0},
}


def merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge ``extra`` into a copy of ``base``."""
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


@pytest.fixture
def raw_level() -> dict[str, Any]:
    return copy.deepcopy(BASE_LEVEL)


def shipped_level_paths() -> list[Path]:
    return sorted(LEVELS.glob("*.toml"))
