"""Render + detect one 640 x 480 frame on one core (goal: 2,000 frames per second).

Run with ``pytest benchmarks/test_bench_vision.py``; each case reports its frames per
second in ``extra_info`` and prints it. The robot drives a circle at 0.25 m/s seen at
15 fps, so consecutive frames move it by a few pixels, as in a run.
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
    state = {"k": 0}

    def step() -> Any:
        k = state["k"]
        state["k"] = (k + 1) % len(poses)
        found = detector.detect(renderer.render(poses[k]))
        assert found is not None
        return found

    return step


CASES: dict[str, tuple[CameraSpec, Refresh, int]] = {
    "default": (CameraSpec(), "roi", 1),
    "motion-blur-3-subposes": (CameraSpec(), "roi", 3),
    "full-frame-noise": (CameraSpec(), "full", 1),
    "optics-blur": (CameraSpec(optics_blur_sigma_px=0.7), "roi", 1),
}


@pytest.mark.parametrize("case", list(CASES))
def test_render_and_detect_fps(benchmark: Any, case: str) -> None:
    spec, refresh, sub = CASES[case]
    step = make_step(spec, refresh, sub)
    for _ in range(50):  # warm up caches and the region of interest
        step()
    benchmark.pedantic(step, rounds=3000, iterations=1, warmup_rounds=100)
    fps = 1.0 / benchmark.stats.stats.median
    benchmark.extra_info["frames_per_second"] = round(fps)
    print(f"\n{case}: render + detect {1e6 / fps:.0f} us per frame, {fps:.0f} frames/s (median)")
