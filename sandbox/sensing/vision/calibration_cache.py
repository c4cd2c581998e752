"""The automatic camera calibration, cached on disk so that it runs once per camera.

``calibration = "auto"`` calibrates the level's camera from rendered checkerboard views
(:func:`~sandbox.sensing.vision.calibration.calibrate`, a few seconds). The result is a
function of the camera's parameters, the arena, the seed and the code that computes it,
so it is cached in the user's cache folder (``platformdirs.user_cache_path("skidsteer")``,
``~/.cache/skidsteer`` on Linux, or the folder ``SKIDSTEER_CACHE_DIR`` names) as
``calibration/KEY.json``, where KEY is a SHA-256 of all of those: a changed camera, arena
or calibration code gets a new entry. The file is the calibration's own JSON, whose
floats round-trip exactly, so a cached calibration equals a fresh one bit for bit and a
run stays a function of its level and seed. An unreadable entry is recomputed; a cache
that cannot be written is skipped.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from sandbox.sensing.vision import calibration as calibration_module
from sandbox.sensing.vision import camera as camera_module
from sandbox.sensing.vision import render as render_module
from sandbox.sensing.vision.calibration import Calibration, CalibrationError, calibrate
from sandbox.sensing.vision.camera import CameraSpec
from sandbox.world.level import Arena

SEED = 0
"""The seed of the automatic calibration's board poses and noise."""


def cache_dir() -> Path:
    """The folder the calibrations are cached in."""
    override = os.environ.get("SKIDSTEER_CACHE_DIR")
    if override:
        return Path(override) / "calibration"
    import platformdirs

    return Path(platformdirs.user_cache_path("skidsteer", appauthor=False)) / "calibration"


def cache_key(camera: CameraSpec, arena: Arena, seed: int = SEED) -> str:
    """The SHA-256 of the camera, the arena, the seed and the calibration code."""
    digest = hashlib.sha256()
    digest.update(
        json.dumps(
            {
                "camera": camera.model_dump(mode="json"),
                "arena": arena.model_dump(mode="json"),
                "seed": seed,
            },
            sort_keys=True,
        ).encode()
    )
    for module in (calibration_module, camera_module, render_module):
        if module.__file__ is not None:
            digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()


def cache_path(camera: CameraSpec, arena: Arena, seed: int = SEED) -> Path:
    """Where the calibration of ``camera`` over ``arena`` is cached."""
    return cache_dir() / f"{cache_key(camera, arena, seed)[:32]}.json"


def is_cached(camera: CameraSpec, arena: Arena, seed: int = SEED) -> bool:
    """Whether the calibration of ``camera`` is on disk already (the start will be quick)."""
    return cache_path(camera, arena, seed).is_file()


def cached_calibration(camera: CameraSpec, arena: Arena, seed: int = SEED) -> Calibration:
    """``calibrate(camera, default_rng(seed), arena=arena)``, read from the cache if there.

    Raises:
        CalibrationError: the calibration itself failed.
    """
    path = cache_path(camera, arena, seed)
    if path.is_file():
        try:
            return Calibration.load(path)
        except CalibrationError:
            pass  # a damaged entry: computed again and rewritten
    result = calibrate(camera, np.random.default_rng(seed), arena=arena)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        result.save(tmp)
        tmp.replace(path)
    except OSError:
        pass  # no writable cache: the next start calibrates again
    return result
