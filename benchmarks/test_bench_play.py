"""Frame time of the play window, drawing included, idle and under load.

Run with ``pytest benchmarks/test_bench_play.py --benchmark-only``. One round is one
frame at simulation speed 1: the frame's events, the control steps of 1/60 s (0 or 1 at
50 Hz, 5 in 6 frames), the scene, the panel and ``display.update``. By default SDL's
dummy video driver (headless); ``SDL_VIDEODRIVER=x11`` with a display (Xvfb works)
measures a real window, the X server included.

Goals, stored with the measured figures in each benchmark's ``extra_info`` (``goal_met``):

- idle: 60 fps with 5x headroom on one core, a median frame under 1 / (5 * 60) s = 3.3 ms;
- under load (``test_frame_under_load``: two busy processes, as many as this machine's two
  cores, started for the benchmark and stopped after it): the 99th percentile of the
  frame time at or below 25 ms (no visible hitch at 60 fps beyond one late frame), with
  the vision level, whose camera inset changes 15 times a second.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pygame

from sandbox.play.app import FPS, FixedClock, PlayApp
from sandbox.play.session import PlaySetup, Session
from sandbox.world.level import load_level
from tests.conftest import LEVELS

GOAL_S = 1.0 / (5 * FPS)
"""The frame time goal: 60 fps with 5x headroom [s]."""

LOADED_P99_GOAL_S = 0.025
"""The 99th percentile frame time goal with two busy background processes [s]."""

BUSY = "while True: pass"
"""What each background process runs."""

ROUNDS = 900
"""Frames per benchmark (15 s of simulation at speed 1)."""


@pytest.fixture(params=["physics", "kinematic"])
def app(request: Any) -> Iterator[PlayApp]:
    """The spline level with rocks (one movable), 1280 x 800, its trail filled."""
    level = load_level(LEVELS / "spline-rocks.toml", ["timing.duration_s=60"])
    session = Session(
        PlaySetup(level=level, controller=level.controller.name, backend=request.param)
    )
    play = PlayApp(session, clock=FixedClock(1.0 / FPS), size=(1280, 800))
    play.run(12 * FPS)  # 12 s: the trail is full
    yield play
    play.close()


def _report(benchmark: Any) -> float:
    median = float(benchmark.stats.stats.median)
    benchmark.extra_info["median_ms"] = 1e3 * median
    benchmark.extra_info["fps_headroom_x"] = 1.0 / (FPS * median)
    benchmark.extra_info["goal_met"] = median < GOAL_S
    return median


def test_frame(benchmark: Any, app: PlayApp) -> None:
    steps = app.session.sim.step_index
    benchmark.pedantic(app.frame, rounds=ROUNDS, iterations=1, warmup_rounds=30)
    _report(benchmark)
    taken = app.session.sim.step_index - steps
    assert abs(taken - (ROUNDS + 30) * 50 / FPS) <= 1  # the simulation kept its own rate
    assert not app.session.done


def test_draw_only(benchmark: Any, app: PlayApp) -> None:
    def draw() -> None:
        app.draw()
        pygame.display.flip()

    benchmark.pedantic(draw, rounds=ROUNDS, iterations=1, warmup_rounds=30)
    _report(benchmark)


@pytest.fixture
def busy() -> Iterator[list[subprocess.Popen[bytes]]]:
    """Two busy processes (as many as the machine's cores) for the benchmark's duration."""
    procs = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(2)]
    yield procs
    for proc in procs:
        proc.kill()
        proc.wait()


@pytest.fixture(params=["spline-rocks", "paper-circle-vision"])
def loaded_app(request: Any) -> Iterator[PlayApp]:
    """The spline level with rocks, or the vision level (camera inset on), physics
    backend, in a window for a 1280 x 720 screen, its trail filled."""
    level = load_level(LEVELS / f"{request.param}.toml", ["timing.duration_s=60"])
    session = Session(PlaySetup(level=level, controller=level.controller.name, backend="physics"))
    play = PlayApp(session, clock=FixedClock(1.0 / FPS), size=(1200, 610))
    play.run(12 * FPS)  # 12 s: the trail is full
    yield play
    play.close()


def test_frame_under_load(benchmark: Any, loaded_app: PlayApp, busy: list[Any]) -> None:
    play = loaded_app
    level = play.session.level.name
    benchmark.pedantic(play.frame, rounds=ROUNDS, iterations=1, warmup_rounds=30)
    data = np.asarray(benchmark.stats.stats.data)
    p99 = float(np.percentile(data, 99))
    benchmark.extra_info["driver"] = pygame.display.get_driver()
    benchmark.extra_info["median_ms"] = 1e3 * float(np.median(data))
    benchmark.extra_info["p99_ms"] = 1e3 * p99
    benchmark.extra_info["max_ms"] = 1e3 * float(data.max())
    benchmark.extra_info["goal_p99_ms"] = 1e3 * LOADED_P99_GOAL_S
    benchmark.extra_info["goal_met"] = p99 <= LOADED_P99_GOAL_S
    print(
        f"\n{level} under load ({benchmark.extra_info['driver']}): median "
        f"{benchmark.extra_info['median_ms']:.2f} ms, p99 {1e3 * p99:.2f} ms "
        f"(goal <= {1e3 * LOADED_P99_GOAL_S:.0f} ms: "
        f"{'met' if p99 <= LOADED_P99_GOAL_S else 'MISSED'})"
    )
    assert all(proc.poll() is None for proc in busy)  # the load was there throughout
