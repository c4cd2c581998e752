"""How fast SIGINT and SIGTERM stop a command: from the signal to the process's exit.

Goal: within 2 s for ``run`` (physics backend), ``sweep`` with one and with two workers,
and ``compare``. Each command is started in its own process, given time to get going,
signalled, and timed until it exits (with code 130, its outputs written).

Run with ``pytest benchmarks/test_bench_interrupt.py -s``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

LEVEL = str(Path(__file__).resolve().parent.parent / "levels" / "paper-line.toml")
GOAL_S = 2.0

COMMANDS = {
    "run physics": ["run", LEVEL, "--duration", "3600", "--no-plots", "-q"],
    "sweep 1 worker": ["sweep", LEVEL, "--seeds", "200", "--workers", "1", "-q"],
    "sweep 2 workers": ["sweep", LEVEL, "--seeds", "200", "--workers", "2", "-q"],
    "compare": ["compare", LEVEL, "-c", "smc1,kanayama", "--seeds", "100", "-q"],
}


def stop_time(args: list[str], out: Path, signum: int) -> float:
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "sandbox", *args, "-o", str(out)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(5.0)
    assert proc.poll() is None
    start = time.perf_counter()
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    elapsed = time.perf_counter() - start
    assert proc.returncode == 130 and "Traceback" not in err, err
    return elapsed


@pytest.mark.parametrize("name", list(COMMANDS))
def test_signal_stops_command(benchmark: Any, tmp_path: Path, name: str) -> None:
    signum = signal.SIGTERM if "2" in name else signal.SIGINT
    elapsed = benchmark.pedantic(
        stop_time, args=(COMMANDS[name], tmp_path / "out", signum), rounds=1, iterations=1
    )
    met = elapsed <= GOAL_S
    benchmark.extra_info.update(stop_s=elapsed, goal_met=met)
    print(
        f"\n{name}: stopped {elapsed:.2f} s after {signal.Signals(signum).name} "
        f"(goal <= {GOAL_S:g} s: {'met' if met else 'MISSED'})"
    )
