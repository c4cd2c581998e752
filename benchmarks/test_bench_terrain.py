"""Cost of the terrain lookup, which the physics backend makes once per physics step.

Run with ``pytest benchmarks/test_bench_terrain.py``. The points are a robot's track
contacts (two lines of n / 2, 10 cm long, 9.5 cm apart) in the middle of a patch, as on
most steps of a run; the exact crossing test (the path taken when a contact stands within
a grid cell of a patch boundary) is timed beside the raster lookup. Goal: a lookup of 8
contacts within 10 us, a small part of a physics step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sandbox.world.level import load_level
from sandbox.world.shipped import shipped_levels
from sandbox.world.terrain import TerrainMap

GOAL_US = 10.0
"""Goal for one lookup of 8 contacts [us]."""


def contacts(n: int, centre: tuple[float, float]) -> np.ndarray[Any, np.dtype[np.float64]]:
    xs = np.linspace(-0.05, 0.05, n // 2)
    left = np.column_stack([xs, np.full(n // 2, 0.0475)])
    right = np.column_stack([xs, np.full(n // 2, -0.0475)])
    return np.vstack([left, right]) + np.asarray(centre)


def terrain_map(name: str) -> TerrainMap:
    path = next(p for p in shipped_levels() if p.stem == name)
    return TerrainMap.from_level(load_level(path))


# (level, a point inside one of its patches, away from every boundary)
CASES = {"terrain-circle": (2.0, 1.8), "terrain-figure-eight": (2.12, 1.3)}


@pytest.mark.parametrize("method", ["coefficients", "exact"])
@pytest.mark.parametrize("n", [8, 64])
@pytest.mark.parametrize("level", list(CASES))
def test_lookup(benchmark: Any, level: str, n: int, method: str) -> None:
    terrain = terrain_map(level)
    xy = contacts(n, CASES[level])
    assert (terrain.patch_index(xy) >= 0).all()  # on a patch: the lookup does real work
    call = terrain.coefficients if method == "coefficients" else terrain._exact_columns
    benchmark.pedantic(call, args=(xy,), rounds=200, iterations=50, warmup_rounds=5)
    median_us = benchmark.stats.stats.median * 1e6
    benchmark.extra_info["median_us"] = median_us
    verdict = ""
    if method == "coefficients" and n == 8:
        verdict = f" (goal <= {GOAL_US:g} us: {'met' if median_us <= GOAL_US else 'MISSED'})"
    print(f"\n{level}, {n} contacts, {method}: {median_us:.1f} us median{verdict}")
