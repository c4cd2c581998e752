"""Peak memory of long runs: the log streams to disk, so memory does not grow with length.

Each run executes in a fresh process (``skidsteer run ... --no-plots``). Its memory is
sampled from ``/proc/PID/status`` every 20 ms: the resident set (``VmRSS``) and its
anonymous part (``RssAnon``: the heap, what the process really holds; the rest is
file-backed pages, here mostly the log's spill file mapped back in at the end of the run,
which the kernel can drop at any time). Three lengths: 1 min (the base line), 1 h on the
physics backend and 10 h on the kinematic backend (10 h of physics is 18 million physics
steps, many minutes of wall time; the log, which is what grows, is the same size).

Goal: the 10 h run's peak anonymous memory is within 250 MB of the 1 min run's (before
the log streamed, the rows alone took about 800 bytes each as Python tuples: 1.4 GB for
10 h). What still grows is the end of the run, where the metrics compute on whole
columns (8 bytes per row per temporary array).

Run with ``pytest benchmarks/test_bench_memory.py -s``; figures go to ``extra_info``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

LEVEL = str(Path(__file__).resolve().parent.parent / "levels" / "paper-line.toml")
GOAL_MB = 250.0


def _status_mb(pid: int) -> dict[str, float]:
    found: dict[str, float] = {}
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return found
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key in ("VmRSS", "RssAnon", "RssFile"):
            found[key] = int(value.split()[0]) / 1024.0
    return found


def peak_mb(tmp: Path, backend: str, duration_s: float) -> dict[str, float]:
    out = tmp / f"{backend}-{duration_s:g}"
    start = time.perf_counter()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sandbox",
            "run",
            LEVEL,
            "-b",
            backend,
            "--duration",
            str(duration_s),
            "--no-plots",
            "-q",
            "-o",
            str(out),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    peak = {"VmRSS": 0.0, "RssAnon": 0.0, "RssFile": 0.0}
    while proc.poll() is None:
        for key, value in _status_mb(proc.pid).items():
            peak[key] = max(peak[key], value)
        time.sleep(0.02)
    _, err = proc.communicate()
    assert proc.returncode in (0, 1), err
    rows = json.loads((out / "summary.json").read_text())["control_steps"]
    return {**peak, "wall_s": time.perf_counter() - start, "rows": rows}


def test_peak_memory_of_long_runs(benchmark: Any, tmp_path: Path) -> None:
    base = peak_mb(tmp_path, "kinematic", 60.0)
    hour = peak_mb(tmp_path, "physics", 3600.0)
    ten = benchmark.pedantic(peak_mb, args=(tmp_path, "kinematic", 36000.0), rounds=1, iterations=1)
    growth = ten["RssAnon"] - base["RssAnon"]
    met = growth <= GOAL_MB
    benchmark.extra_info.update(
        base_1min=base, physics_1h=hour, kinematic_10h=ten, anon_growth_mb=growth, goal_met=met
    )
    for name, m in (("1 min kinematic", base), ("1 h physics", hour), ("10 h kinematic", ten)):
        print(
            f"\n{name}: {m['rows']:,.0f} rows in {m['wall_s']:.1f} s; peak RSS "
            f"{m['VmRSS']:.0f} MB, of it anonymous {m['RssAnon']:.0f} MB, "
            f"file-backed {m['RssFile']:.0f} MB"
        )
    print(
        f"anonymous memory growth 1 min -> 10 h: {growth:.0f} MB "
        f"(goal <= {GOAL_MB:g} MB: {'met' if met else 'MISSED'})"
    )
