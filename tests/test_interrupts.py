"""SIGINT and SIGTERM stop every long command with exit code 130, keeping what finished.

Each test starts a real ``skidsteer`` process, waits until it is visibly at work, sends
the signal and checks the exit code, that stderr holds no traceback, and what was kept.
The wait for the process to end is a guard against a hang, not a speed check (the stop
time is measured in ``benchmarks/test_bench_interrupt.py``).
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
HANG_GUARD_S = 60.0


def start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
    return subprocess.Popen(
        [sys.executable, "-m", "sandbox", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for(condition: Callable[[], bool], proc: subprocess.Popen[str]) -> None:
    deadline = time.monotonic() + HANG_GUARD_S
    while not condition():
        if proc.poll() is not None:
            raise AssertionError(f"ended before the signal: {proc.communicate()}")
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError("the command never got going")
        time.sleep(0.05)


def stop(proc: subprocess.Popen[str], signum: int) -> str:
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=HANG_GUARD_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError("the command did not stop on the signal") from None
    assert proc.returncode == 130, err
    assert "Traceback" not in err, err
    assert "interrupted" in err
    return err


def rows(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_run_keeps_its_log_and_summary(tmp_path: Path, signum: int) -> None:
    out = tmp_path / "run"
    # 10 h simulated: it would run for minutes
    proc = start(
        [
            "run",
            str(ROOT / "levels" / "paper-line.toml"),
            "-b",
            "kinematic",
            "--duration",
            "36000",
            "--no-plots",
            "-q",
            "-o",
            str(out),
        ],
        tmp_path,
    )
    wait_for(lambda: len(rows(out / "log.csv")) >= 4096, proc)  # a chunk streamed
    stop(proc, signum)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["passed"] is False
    assert summary["error"].startswith("interrupted at t = ")
    # the log on disk holds every step the summary counts
    assert len(rows(out / "log.csv")) == summary["control_steps"] >= 4096


@pytest.mark.parametrize("workers", [1, 2])
def test_sweep_keeps_every_finished_row(tmp_path: Path, workers: int) -> None:
    out = tmp_path / "sweep"
    proc = start(
        [
            "sweep",
            str(ROOT / "levels" / "paper-line.toml"),
            "-b",
            "kinematic",
            "--seeds",
            "400",
            "--duration",
            "4",
            "--workers",
            str(workers),
            "--no-plots",
            "-q",
            "-o",
            str(out),
        ],
        tmp_path,
    )
    wait_for(lambda: len(rows(out / "sweep.csv")) >= 2, proc)
    stop(proc, signal.SIGINT if workers == 1 else signal.SIGTERM)
    kept = rows(out / "sweep.csv")
    assert 2 <= len(kept) < 400  # stopped early, with the finished rows
    assert all(r["error"] == "" for r in kept)  # no interrupted run became an error row
    result = json.loads((out / "sweep.json").read_text())
    assert result["interrupted"] is True


def test_compare_keeps_its_rows(tmp_path: Path) -> None:
    out, marker = tmp_path / "cmp", tmp_path / "started"
    plugin = tmp_path / "marked.py"  # feedforward that leaves a mark: the runs have begun
    plugin.write_text(
        "from pathlib import Path\n"
        "from controllers.feedforward import Feedforward\n"
        "class Marked(Feedforward):\n"
        "    def control(self, obs):\n"
        f"        Path({str(marker)!r}).touch()\n"
        "        return super().control(obs)\n"
    )
    proc = start(
        [
            "compare",
            str(ROOT / "levels" / "paper-line.toml"),
            "-c",
            f"{plugin}:Marked",
            "-b",
            "kinematic",
            "--seeds",
            "5000",
            "--set",
            "timing.duration_s=2",
            "-q",
            "-o",
            str(out),
        ],
        tmp_path,
    )
    wait_for(marker.exists, proc)
    time.sleep(2.0)  # runs of 100 kinematic steps: many finish in that time
    err = stop(proc, signal.SIGTERM)
    data = json.loads((out / "comparison.json").read_text())
    assert 0 < len(data["runs"]) < 5000
    assert f"{len(data['runs'])} finished runs kept" in err
    assert (out / "comparison.md").exists()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_play_keeps_its_outputs_and_recording(tmp_path: Path, signum: int) -> None:
    out, record = tmp_path / "play", tmp_path / "rec.json"
    proc = start(
        [
            "play",
            str(ROOT / "levels" / "paper-line.toml"),
            "-b",
            "kinematic",
            "--no-compare",
            "--record",
            str(record),
            "-o",
            str(out),
        ],
        tmp_path,
    )
    assert proc.stdout is not None
    assert "Ctrl-C" in proc.stdout.readline()  # the window is open: the session runs
    time.sleep(1.0)  # a second of play (SDL's dummy driver, in real time)
    stop(proc, signum)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["control_steps"] > 0
    assert len(rows(out / "log.csv")) == summary["control_steps"]
    assert json.loads(record.read_text())["inputs"] is not None
