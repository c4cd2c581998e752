"""The automatic camera calibration cached on disk: keyed by the camera, equal to a fresh one."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from sandbox.sensing.vision import calibration_cache as cache
from sandbox.world.level import load_level
from tests.conftest import LEVELS


@pytest.fixture
def level() -> Any:
    return load_level(LEVELS / "paper-circle-vision.toml")


def test_the_second_start_reads_what_the_first_computed(
    level: Any, tmp_path: Path, monkeypatch: Any
) -> None:
    monkeypatch.setenv("SKIDSTEER_CACHE_DIR", str(tmp_path))
    camera, arena = level.sensor.camera, level.arena
    assert not cache.is_cached(camera, arena)
    fresh = cache.cached_calibration(camera, arena)  # computed, then written
    path = cache.cache_path(camera, arena)
    assert path.parent == tmp_path / "calibration" and path.is_file()
    calls: list[Any] = []
    monkeypatch.setattr(cache, "calibrate", lambda *a, **k: calls.append(a))
    again = cache.cached_calibration(camera, arena)
    assert calls == []  # read, not computed
    assert again == fresh  # bit for bit: every float round-trips through the JSON
    assert again.model_dump_json() == fresh.model_dump_json()


def test_the_key_follows_the_camera_the_arena_and_the_seed(level: Any) -> None:
    camera, arena = level.sensor.camera, level.arena
    key = cache.cache_key(camera, arena)
    assert cache.cache_key(camera, arena) == key
    moved = camera.model_copy(update={"height_m": camera.height_m + 0.01})
    assert cache.cache_key(moved, arena) != key
    wider = arena.model_copy(update={"width_m": arena.width_m + 0.1})
    assert cache.cache_key(camera, wider) != key
    assert cache.cache_key(camera, arena, seed=1) != key


def test_a_damaged_entry_is_computed_again(level: Any, tmp_path: Path, monkeypatch: Any) -> None:
    monkeypatch.setenv("SKIDSTEER_CACHE_DIR", str(tmp_path))
    camera, arena = level.sensor.camera, level.arena
    path = cache.cache_path(camera, arena)
    path.parent.mkdir(parents=True)
    path.write_text("{not json")
    calls: list[Any] = []

    class Computed:
        def save(self, target: Path) -> None:
            Path(target).write_text("{}")

    monkeypatch.setattr(cache, "calibrate", lambda *a, **k: calls.append(a) or Computed())
    result = cache.cached_calibration(camera, arena)
    assert len(calls) == 1 and isinstance(result, Computed)


def test_the_cache_is_the_users_by_default(monkeypatch: Any) -> None:
    monkeypatch.delenv("SKIDSTEER_CACHE_DIR", raising=False)
    import platformdirs

    expected = Path(platformdirs.user_cache_path("skidsteer", appauthor=False))
    assert cache.cache_dir() == expected / "calibration"
    assert os.fspath(cache.cache_dir()).endswith("calibration")
