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
    if not RESULTS:
        return
    write = terminalreporter.write_line
    terminalreporter.section("physics steps per second (medians)")
    for name, rate in RESULTS.items():
        write(f"{name:>12}: {rate:12,.0f} steps/s")
    runs = [name for name in RESULTS if name.startswith("run ")]
    pairs = [("bare", "advance"), ("bare", "runner"), ("bare, alt.", "advance, alt."),
             *((f"bare ({name[4:]})", name) for name in runs)]
    for bare, name in pairs:
        if bare in RESULTS and name in RESULTS:
            write(f"{name} cost / {bare} cost: {RESULTS[bare] / RESULTS[name]:.2f} (goal <= 2.4)")
    for name in ("runner", *runs):
        if name in RESULTS:
            verdict = "met" if RESULTS[name] >= 1e5 else "MISSED"
            write(f"{name} goal >= 100,000 steps/s: {verdict}")
