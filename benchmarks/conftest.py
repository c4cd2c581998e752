"""Collects the steps per second of the physics benchmarks and prints their ratios."""

from __future__ import annotations

from typing import Any

import pytest

RESULTS: dict[str, float] = {}
"""Benchmark name -> median physics steps per second."""


@pytest.fixture
def results() -> dict[str, float]:
    """The shared name -> steps per second table printed at the end."""
    return RESULTS


WHOLE_RUNS: dict[str, tuple[float, float, float]] = {}
"""Whole run -> (time / time of 30,000 bare steps, largest and final gap to the converged
physics [m])."""


@pytest.fixture
def whole_runs() -> dict[str, tuple[float, float, float]]:
    """The shared whole-run table printed at the end."""
    return WHOLE_RUNS


@pytest.fixture
def record_steps() -> Any:
    """Record ``steps / median round time`` of a finished benchmark under ``name``."""

    def record(name: str, benchmark: Any, steps: int) -> float:
        rate = steps / benchmark.stats.stats.median
        benchmark.extra_info["steps_per_s"] = rate
        RESULTS[name] = rate
        return rate

    return record


def pytest_terminal_summary(terminalreporter: Any) -> None:
    write = terminalreporter.write_line
    if WHOLE_RUNS:
        terminalreporter.section("whole 60 s runs against 30,000 bare pymunk steps")
        for name, (ratio, worst, final) in WHOLE_RUNS.items():
            verdict = "met" if ratio <= 0.5 else "MISSED"
            write(
                f"{name}: {ratio:.2f} x bare (goal <= 0.5: {verdict}); gap to the "
                f"converged physics: max {1e3 * worst:.2f} mm, final {1e3 * final:.2f} mm"
            )
    if not RESULTS:
        return
    terminalreporter.section("physics steps per second (medians)")
    for name, rate in RESULTS.items():
        write(f"{name:>12}: {rate:12,.0f} steps/s")
    runs = [name for name in RESULTS if name.startswith("run ")]
    pairs = [
        ("bare", "advance"),
        ("bare", "runner"),
        ("bare, alt.", "advance, alt."),
        *((f"bare ({name[4:]})", name) for name in runs),
    ]
    for bare, name in pairs:
        if bare in RESULTS and name in RESULTS:
            write(f"{name} step cost / {bare} step cost: {RESULTS[bare] / RESULTS[name]:.2f}")
