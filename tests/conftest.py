"""Shared fixtures. Tests run headless."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(autouse=True, scope="session")
def _user_folders_apart(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """Keep the camera-calibration cache and the high scores out of the user's folders.

    One cache for the whole session (and the processes it starts), so each camera is
    calibrated once per test run, never reused from an earlier one. Under pytest-xdist each
    worker is a session with its own temporary folders, so workers never share a cache.
    """
    saved = {k: os.environ.get(k) for k in ("SKIDSTEER_CACHE_DIR", "SKIDSTEER_DATA_DIR")}
    os.environ["SKIDSTEER_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
    os.environ["SKIDSTEER_DATA_DIR"] = str(tmp_path_factory.mktemp("data"))
    yield
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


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
