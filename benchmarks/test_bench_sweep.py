"""Sweep scaling: wall time of one sweep with one worker and with two.

Goal: at least 1.8x faster with two workers than with one on a two-core
machine. One worker runs in the calling process; two workers are spawn-started
processes, so the ratio includes their start-up (about 0.7 s each, in parallel: importing
numpy, scipy, pymunk and pydantic). The sweep is sized so that the runs dominate.

Run with ``pytest benchmarks/test_bench_sweep.py``; the measured ratio is printed and
stored in the benchmark's ``extra_info``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from sandbox.tools.sweep import SweepConfig, run_sweep

LEVEL = str(Path(__file__).resolve().parent.parent / "levels" / "paper-circle.toml")
RUNS = int(os.environ.get("SKIDSTEER_BENCH_SWEEP_RUNS", "32"))
DURATION_S = 150.0
GOAL = 1.8


def sweep(workers: int, batch: int = 0, runs: int = RUNS) -> float:
    config = SweepConfig(
        level_file=LEVEL,
        controller="smc1",
        seeds=runs,
        backend="physics",
        duration_s=DURATION_S,
        workers=workers,
        batch=batch,
        randomize={"start_xy_m": 0.02, "mu_scale": 0.1},
    )
    start = time.perf_counter()
    result = run_sweep(config)
    wall = time.perf_counter() - start
    assert len(result.rows) == runs and not any(r["error"] for r in result.rows)
    return wall


def test_sweep_scales_to_two_workers(benchmark: pytest.FixtureRequest) -> None:
    if (os.cpu_count() or 1) < 2:
        pytest.skip("needs two cores")
    one = sweep(1)
    two = benchmark.pedantic(sweep, args=(2,), rounds=1, iterations=1)  # type: ignore[attr-defined]
    ratio = one / two
    steps = RUNS * DURATION_S * 500
    benchmark.extra_info.update(  # type: ignore[attr-defined]
        runs=RUNS,
        one_worker_s=one,
        two_workers_s=two,
        speedup=ratio,
        physics_steps_per_s_one=steps / one,
        physics_steps_per_s_two=steps / two,
    )
    print(
        f"\nsweep of {RUNS} x {DURATION_S:g} s physics runs: 1 worker {one:.2f} s, "
        f"2 workers {two:.2f} s, speedup {ratio:.2f}x (goal {GOAL}x: "
        f"{'met' if ratio >= GOAL else 'MISSED'})"
    )
    benchmark.extra_info["goal_met"] = ratio >= GOAL  # type: ignore[attr-defined]


def test_batched_sweep_on_one_worker(benchmark: pytest.FixtureRequest) -> None:
    """``--batch 32``: runs of a grid point share one pymunk space (``sandbox.tools.batch``)."""
    runs = 32
    plain = sweep(1, runs=runs)
    batched = benchmark.pedantic(sweep, args=(1, 32, runs), rounds=1, iterations=1)  # type: ignore[attr-defined]
    benchmark.extra_info.update(
        plain_s=plain,
        batched_s=batched,  # type: ignore[attr-defined]
        speedup=plain / batched,
    )
    print(
        f"\nsweep of {runs} runs on one worker: {plain:.2f} s one at a time, "
        f"{batched:.2f} s batched by 32, speedup {plain / batched:.2f}x"
    )
