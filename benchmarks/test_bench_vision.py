"""Render + detect one 640 x 480 frame on one core.

Goals: 2,000 frames per second with the ideal camera (``default``), 1,000 with the webcam
preset (``webcam``: temporal shot and read noise, JPEG, rolling shutter, auto gain,
vignetting, optics blur, thin-prism lens, plate checks, adaptive threshold).

Run with ``pytest benchmarks/test_bench_vision.py``; each case reports its frames per
second in ``extra_info`` and prints it with met / MISSED. The robot drives a circle at
0.25 m/s seen at 15 fps, so consecutive frames move it by a few pixels, as in a run.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any, Literal

import cv2
import numpy as np
import pytest

from sandbox.sensing.vision.camera import Camera, CameraSpec
from sandbox.sensing.vision.detect import PlateDetector
from sandbox.sensing.vision.render import FrameRenderer
from sandbox.world.level import validate_level
from sandbox.world.types import Pose

Refresh = Literal["roi", "full"]

LEVEL = validate_level(
    {
        "name": "bench",
        "start": {"x_m": 1.2, "y_m": 1.35},
        "trajectory": {"kind": "line", "start_m": [1.2, 1.35]},
        "stones": [
            {"kind": "bump", "x_m": 0.8, "y_m": 0.9},
            {"kind": "rock", "x_m": 1.9, "y_m": 2.3},
        ],
    }
)


@pytest.fixture(autouse=True)
def one_core() -> Iterator[None]:
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    yield
    cv2.setNumThreads(threads)


RATE = 0.25 / 0.8
"""Angular rate of the benchmark's circle [rad/s]."""


def circle_rates(poses: Pose | list[Pose]) -> list[tuple[float, float, float]]:
    """World velocities (vx, vy, r) of the circle's sub-poses (for the rolling shutter)."""
    seq = [poses] if isinstance(poses, Pose) else poses
    return [(0.25 * math.cos(p.theta), 0.25 * math.sin(p.theta), RATE) for p in seq]


def circle(k: int, sub: int = 1, exposure_s: float = 0.0) -> Pose | list[Pose]:
    """The pose (or exposure sub-poses) of frame k on a 0.8 m circle at 0.25 m/s."""
    rate = 0.25 / 0.8  # [rad/s]

    def at(t: float) -> Pose:
        a = rate * t
        return Pose(1.2 + 0.8 * math.cos(a), 1.35 + 0.8 * math.sin(a), a + math.pi / 2)

    t = k / 15
    if sub == 1:
        return at(t)
    return [at(t - exposure_s * (i + 0.5) / sub) for i in range(sub)]


def make_step(spec: CameraSpec, refresh: Refresh = "roi", sub: int = 1) -> Callable[[], Any]:
    camera = Camera(spec, LEVEL.arena)
    renderer = FrameRenderer(LEVEL, camera, np.random.default_rng(0), refresh=refresh)
    detector = PlateDetector(camera.model, spec, LEVEL.robot)
    poses = [circle(k, sub, spec.exposure_s) for k in range(900)]
    rates = [circle_rates(p) if spec.rolling_shutter_s > 0 else None for p in poses]
    state = {"k": 0}

    def step() -> Any:
        k = state["k"]
        state["k"] = (k + 1) % len(poses)
        found = detector.detect(renderer.capture(poses[k], t=k / 15, rates=rates[k]))
        assert found is not None
        return found

    return step


CASES: dict[str, tuple[CameraSpec, Refresh, int]] = {
    "default": (CameraSpec(), "roi", 1),
    "webcam": (CameraSpec(preset="webcam"), "roi", 1),
    "motion-blur-3-subposes": (CameraSpec(), "roi", 3),
    "full-frame-noise": (CameraSpec(), "full", 1),
    "optics-blur": (CameraSpec(optics_blur_sigma_px=0.7), "roi", 1),
}


GOALS = {"default": 2000, "webcam": 1000}
"""Frames per second each case should reach."""


@pytest.mark.parametrize("case", list(CASES))
def test_render_and_detect_fps(benchmark: Any, case: str) -> None:
    spec, refresh, sub = CASES[case]
    step = make_step(spec, refresh, sub)
    for _ in range(50):  # warm up caches and the region of interest
        step()
    benchmark.pedantic(step, rounds=3000, iterations=1, warmup_rounds=100)
    fps = 1.0 / benchmark.stats.stats.median
    benchmark.extra_info["frames_per_second"] = round(fps)
    goal = GOALS.get(case)
    verdict = "" if goal is None else f" (goal {goal:,}: {'met' if fps >= goal else 'MISSED'})"
    if goal is not None:
        benchmark.extra_info["goal_met"] = fps >= goal
    print(
        f"\n{case}: render + detect {1e6 / fps:.0f} us per frame, {fps:.0f} frames/s "
        f"(median){verdict}"
    )
