"""Peak memory of long runs: the log streams to disk, so memory does not grow with length.

Each run executes in a fresh process (``skidsteer run ... --no-plots``) that reports its
own peak resident set (``ru_maxrss``). Three lengths: 1 min (the base line), 1 h on the
physics backend and 10 h on the kinematic backend (10 h of physics is 18 million physics
steps, several minutes of wall time; the log, which is what grows, is the same size).

Goal: the 10 h run's peak is within 250 MB of the 1 min run's. What still grows is
the end of the run, where the metrics read the log back through a memory map (file-backed
pages count in the resident set) and compute on whole columns (8 bytes per row each); the
rows themselves (about 800 bytes each as Python tuples before) are no longer held.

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

PROBE = """
import resource, sys
from sandbox.cli import main
code = main(sys.argv[1:])
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def peak_rss_mb(tmp: Path, backend: str, duration_s: float) -> tuple[float, float, int]:
    out = tmp / f"{backend}-{duration_s:g}"
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", PROBE, "run", LEVEL, "-b", backend, "--duration",
         str(duration_s), "--no-plots", "-q", "-o", str(out)],
        capture_output=True, text=True, check=False,
    )
    wall = time.perf_counter() - start
    assert done.returncode in (0, 1), done.stderr
    rows = json.loads((out / "summary.json").read_text())["control_steps"]
    return int(done.stdout.split()[-1]) / 1024.0, wall, rows


def test_peak_memory_of_long_runs(benchmark: Any, tmp_path: Path) -> None:
    base, base_wall, _ = peak_rss_mb(tmp_path, "kinematic", 60.0)
    hour, hour_wall, hour_rows = peak_rss_mb(tmp_path, "physics", 3600.0)
    ten, ten_wall, ten_rows = benchmark.pedantic(
        peak_rss_mb, args=(tmp_path, "kinematic", 36000.0), rounds=1, iterations=1)
    growth = ten - base
    met = growth <= GOAL_MB
    benchmark.extra_info.update(
        peak_rss_1min_mb=base, peak_rss_1h_physics_mb=hour, peak_rss_10h_kinematic_mb=ten,
        rows_1h=hour_rows, rows_10h=ten_rows, wall_1h_s=hour_wall, wall_10h_s=ten_wall,
        growth_mb=growth, goal_met=met)
    print(f"\npeak RSS: 1 min kinematic {base:.0f} MB ({base_wall:.1f} s); "
          f"1 h physics {hour:.0f} MB ({hour_rows:,} rows, {hour_wall:.1f} s); "
          f"10 h kinematic {ten:.0f} MB ({ten_rows:,} rows, {ten_wall:.1f} s); "
          f"growth 1 min -> 10 h {growth:.0f} MB (goal <= {GOAL_MB:g} MB: "
          f"{'met' if met else 'MISSED'})")
