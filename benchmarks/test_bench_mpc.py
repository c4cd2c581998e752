"""One MPC step on one core (goal: the OSQP solve in at most 2 ms).

Run with ``pytest benchmarks/test_bench_mpc.py``. The observations are replayed from a
kinematic run of ``paper-line-large-error`` (the robot turning round towards its line,
then tracking it), so the solver sees the warm starts of a real run. Two cases: the
solve alone (``Mpc.solve``, the QP already loaded) and a whole control step (rolling out
and linearising the model, loading the QP, solving). Each reports its median and says
whether the goal was met; nothing is asserted on time.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from controllers.mpc import Mpc
from sandbox.sim.runner import run_level
from sandbox.world.level import load_level
from sandbox.world.types import Observation

LEVEL = Path(__file__).resolve().parent.parent / "levels" / "paper-line-large-error.toml"
GOAL_S = 2e-3
"""One solve at most 2 ms [s]."""


class Recorder(Mpc):
    """An MPC that keeps every observation it was given."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: list[Observation] = []

    def control(self, obs: Observation) -> Any:
        self.seen.append(obs)
        return super().control(obs)


@pytest.fixture(scope="module")
def observations() -> list[Observation]:
    rec = Recorder()
    run_level(load_level(LEVEL), controller=rec, backend="kinematic", duration_s=20.0, plots=False)
    return rec.seen


@pytest.fixture(autouse=True)
def one_core() -> Iterator[None]:
    if hasattr(os, "sched_setaffinity"):
        cores = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {min(cores)})
        yield
        os.sched_setaffinity(0, cores)
    else:
        yield


def _replay(observations: list[Observation]) -> tuple[Mpc, Iterator[Observation]]:
    ctrl = Mpc()
    ctrl.reset(load_level(LEVEL).robot, None)  # type: ignore[arg-type]

    def cycle() -> Iterator[Observation]:
        while True:
            ctrl.reset(load_level(LEVEL).robot, None)  # type: ignore[arg-type]
            yield from observations

    return ctrl, cycle()


def _report(benchmark: Any, name: str) -> None:
    median = benchmark.stats.stats.median
    verdict = "met" if median <= GOAL_S else "MISSED"
    benchmark.extra_info["median_ms"] = 1e3 * median
    print(f"\nMPC {name}: median {1e3 * median:.3f} ms (goal <= 2 ms for the solve): {verdict}")


def test_mpc_solve(benchmark: Any, observations: list[Observation]) -> None:
    ctrl, feed = _replay(observations)

    def setup() -> tuple[tuple[()], dict[str, Any]]:
        ctrl.prepare(next(feed))
        return (), {}

    benchmark.pedantic(ctrl.solve, setup=setup, rounds=len(observations), iterations=1)
    _report(benchmark, "solve")


def test_mpc_control_step(benchmark: Any, observations: list[Observation]) -> None:
    ctrl, feed = _replay(observations)
    benchmark.pedantic(lambda: ctrl.control(next(feed)), rounds=len(observations), iterations=1)
    _report(benchmark, "whole control step")
