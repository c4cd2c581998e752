"""Frame time of the play window, headless (SDL's dummy video driver), drawing included.

Run with ``pytest benchmarks/test_bench_play.py --benchmark-only``. One round is one
frame at simulation speed 1: the frame's events, the control steps of 1/60 s (0 or 1 at
50 Hz, 5 in 6 frames), the scene, the panel and ``display.flip``. The goal is 60 fps
with 5x headroom on one core: a median frame under 1 / (5 * 60) s = 3.3 ms. The median
and the headroom are stored in each benchmark's ``extra_info``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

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

ROUNDS = 900
"""Frames per benchmark (15 s of simulation at speed 1)."""


@pytest.fixture(params=["physics", "kinematic"])
def app(request: Any) -> Iterator[PlayApp]:
    """The spline level with rocks (one movable), 1280 x 800, its trail filled."""
    level = load_level(LEVELS / "spline-rocks.toml", ["timing.duration_s=60"])
    session = Session(PlaySetup(level=level, controller=level.controller.name,
                                backend=request.param))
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
