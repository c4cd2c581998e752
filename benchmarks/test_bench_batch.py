"""Batch physics throughput: robot-steps per second for 64 robots in one pymunk space.

Goal: at least 250,000 robot-steps/s for 64 robots on one core, with every
robot's trajectory within 1e-9 m of a single-robot ``PhysicsBackend`` run with the same
commands. The robots run a randomised level (start pose, friction, stone positions from
the seed) under open-loop wheel commands that curve around the arena's middle.

Run with ``pytest benchmarks/test_bench_batch.py``; figures are printed and stored in
the benchmark's ``extra_info``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from sandbox.backends.physics import PhysicsBackend
from sandbox.tools.batch import BatchPhysics
from sandbox.tools.sweep import randomized_level
from sandbox.world.level import load_level
from sandbox.world.types import WheelSpeeds

LEVELS = Path(__file__).resolve().parent.parent / "levels"
ROBOTS = 64
CONTROL_STEPS = 300  # x 10 physics steps = 6 s
GOAL = 250_000
OPTIONS = {"start_xy_m": 0.05, "start_theta_deg": 10.0, "mu_scale": 0.1, "stone_jitter_m": 0.02}


def commands(count: int, steps: int) -> np.ndarray:
    rng = np.random.default_rng(1)
    base = rng.uniform(3.0, 4.0, (1, count, 1)) + np.array([0.0, 1.0])
    return base + rng.uniform(-0.5, 0.5, (steps, count, 2))


@pytest.mark.parametrize("name", ["paper-circle", "paper-circle-stones"])
def test_batch_throughput(benchmark: pytest.FixtureRequest, name: str) -> None:
    base = load_level(LEVELS / f"{name}.toml")
    levels = [randomized_level(base, seed, OPTIONS)[0] for seed in range(ROBOTS)]
    cmds = commands(ROBOTS, CONTROL_STEPS)
    batch = BatchPhysics(levels)

    def run() -> None:
        batch.reset()
        for k in range(CONTROL_STEPS):
            batch.advance(cmds[k, :, 0], cmds[k, :, 1], 10)

    benchmark.pedantic(run, rounds=3, iterations=1, warmup_rounds=1)  # type: ignore[attr-defined]
    best = benchmark.stats.stats.min  # type: ignore[attr-defined]
    rate = ROBOTS * CONTROL_STEPS * 10 / best

    poses = batch.poses()
    worst = 0.0
    start = time.perf_counter()
    for i, level in enumerate(levels):
        single = PhysicsBackend(level, np.random.default_rng(0))
        for k in range(CONTROL_STEPS):
            single.advance(WheelSpeeds(*cmds[k, i]), 10)
        pose = single.state().pose
        worst = max(worst, math.hypot(pose.x - poses[i, 0], pose.y - poses[i, 1]))
    single_rate = ROBOTS * CONTROL_STEPS * 10 / (time.perf_counter() - start)
    benchmark.extra_info.update(  # type: ignore[attr-defined]
        robot_steps_per_s=rate, single_robot_steps_per_s=single_rate, max_deviation_m=worst
    )
    verdict = "met" if rate >= GOAL else "MISSED"
    benchmark.extra_info["goal_met"] = rate >= GOAL  # type: ignore[attr-defined]
    print(
        f"\n{name}: {ROBOTS} robots, {rate:,.0f} robot-steps/s in the batch "
        f"({single_rate:,.0f} one robot at a time; goal {GOAL:,} {verdict}); "
        f"max deviation {worst:.3g} m"
    )
    assert worst < 1e-9  # correctness, not speed: the batch must match single runs
