"""The headless renderer: determinism, the cached background, the plate's shape."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from sandbox.sensing.vision.camera import Camera, CameraSpec
from sandbox.sensing.vision.render import (
    FrameRenderer,
    polygon_centroid,
    render_frame,
    rocket_plate,
)
from sandbox.world.level import Level, validate_level
from sandbox.world.robot import RP6
from sandbox.world.types import Pose


def make_level(**extra: Any) -> Level:
    raw: dict[str, Any] = {
        "name": "vision",
        "start": {"x_m": 1.2, "y_m": 1.35},
        "trajectory": {"kind": "line", "start_m": [1.2, 1.35]},
    }
    raw.update(extra)
    return validate_level(raw)


STONES = [
    {"kind": "bump", "x_m": 0.8, "y_m": 0.9},
    {"kind": "rock", "x_m": 1.8, "y_m": 2.0, "radius_m": 0.04},
]


def path(n: int) -> list[Pose]:
    return [Pose(0.6 + 0.02 * k, 0.8 + 0.01 * k, 0.3 * k) for k in range(n)]


def test_same_seed_same_frame_bytes() -> None:
    level = make_level(stones=STONES)
    frames = []
    for _ in range(2):
        renderer = FrameRenderer(level, Camera(CameraSpec(), level.arena), np.random.default_rng(7))
        out = [renderer.render(p).tobytes() for p in path(5)]
        out.append(renderer.render(path(3), rocks=[Pose(1.7, 2.0, 0.4)]).tobytes())
        frames.append(out)
    assert frames[0] == frames[1]
    other = FrameRenderer(level, Camera(CameraSpec(), level.arena), np.random.default_rng(8))
    assert other.render(path(1)[0]).tobytes() != frames[0][0]


def test_frame_is_640_by_480_bgr_uint8() -> None:
    level = make_level()
    frame = render_frame(level, CameraSpec(), Pose(1.2, 1.35, 0.0), np.random.default_rng(0))
    assert frame.shape == (480, 640, 3)
    assert frame.dtype == np.uint8
    # The plate is the one saturated thing in view: orange, red well above blue.
    chroma = frame[:, :, 2].astype(int) - frame[:, :, 0]
    assert (chroma > 150).sum() > 50


def test_the_robot_region_is_restored_from_the_background() -> None:
    level = make_level(stones=STONES)
    camera = Camera(CameraSpec(noise_sigma=0.0), level.arena)
    renderer = FrameRenderer(level, camera, np.random.default_rng(0))
    renderer.render(Pose(0.5, 0.5, 0.0))
    frame = renderer.render(Pose(2.0, 2.3, 1.0))
    u, v = camera.project(np.array([[0.5, 0.5, 0.0]]))[0].astype(int)
    window = (slice(v - 25, v + 25), slice(u - 25, u + 25))
    np.testing.assert_array_equal(frame[window], renderer.background[window])
    # No robot, or a robot out of view: the frame is the background.
    np.testing.assert_array_equal(renderer.render(None), renderer.background)
    np.testing.assert_array_equal(renderer.render(Pose(-4.0, 1.0, 0.0)), renderer.background)


def test_roi_and_full_refresh_draw_the_same_frame_without_noise() -> None:
    level = make_level(stones=STONES)
    camera = Camera(CameraSpec(noise_sigma=0.0), level.arena)
    roi = FrameRenderer(level, camera, np.random.default_rng(0), refresh="roi")
    full = FrameRenderer(level, camera, np.random.default_rng(0), refresh="full")
    for pose in path(6):
        np.testing.assert_array_equal(roi.render(pose), full.render(pose))


def test_noise_has_the_specified_sigma() -> None:
    level = make_level()
    camera = Camera(CameraSpec(noise_sigma=4.0), level.arena)
    renderer = FrameRenderer(level, camera, np.random.default_rng(0), refresh="full")
    diff = renderer.render(None).astype(float) - renderer.background
    assert diff.std() == pytest.approx(4.0, rel=0.05)
    assert abs(diff.mean()) < 0.1


def test_moving_a_rock_redraws_the_background() -> None:
    level = make_level(stones=STONES)
    camera = Camera(CameraSpec(noise_sigma=0.0), level.arena)
    renderer = FrameRenderer(level, camera, np.random.default_rng(0))
    before = renderer.render(None, rocks=[Pose(1.8, 2.0, 0.0)]).copy()
    after = renderer.render(None, rocks=[Pose(1.5, 2.0, 0.0)])
    old_u, old_v = camera.project(np.array([[1.8, 2.0, 0.0]]))[0].astype(int)
    new_u, new_v = camera.project(np.array([[1.5, 2.0, 0.0]]))[0].astype(int)
    assert not np.array_equal(before[old_v, old_u], after[old_v, old_u])
    assert not np.array_equal(before[new_v, new_u], after[new_v, new_u])
    empty = FrameRenderer(make_level(stones=STONES[:1]), camera, np.random.default_rng(0))
    # Where the rock was, the floor shows again (floor texture draws come first, same seed).
    np.testing.assert_array_equal(after[old_v, old_u], empty.background[old_v, old_u])


def test_the_rocket_nose_is_the_farthest_point_from_its_centroid() -> None:
    plate = rocket_plate(RP6)
    area, cx, cy = polygon_centroid(plate)
    assert area > 0
    assert (cx, cy) == pytest.approx((0.0, 0.0), abs=1e-12)
    dist = np.hypot(plate[:, 0], plate[:, 1])
    tip = plate[int(np.argmax(dist))]
    assert tip[0] > 0 and tip[1] == pytest.approx(0.0, abs=1e-12)
    behind = dist[plate[:, 0] < 0]
    assert dist.max() > 1.2 * behind.max()
    # The plate lies on the robot's top.
    assert np.abs(plate[:, 0]).max() < RP6.length_m / 2
    assert np.abs(plate[:, 1]).max() < RP6.width_m / 2


def test_motion_blur_averages_the_sub_poses() -> None:
    level = make_level()
    camera = Camera(CameraSpec(noise_sigma=0.0), level.arena)
    renderer = FrameRenderer(level, camera, np.random.default_rng(0))
    a, b = Pose(1.0, 1.0, 0.0), Pose(1.03, 1.0, 0.0)
    blurred = renderer.render([a, b]).astype(int)
    chroma = blurred[:, :, 2] - blurred[:, :, 0]
    sharp = renderer.render(a).astype(int)
    # Half-covered pixels appear: the plate is smeared over both positions.
    partial = ((chroma > 60) & (chroma < 200)).sum()
    sharp_chroma = sharp[:, :, 2] - sharp[:, :, 0]
    sharp_partial = ((sharp_chroma > 60) & (sharp_chroma < 200)).sum()
    assert partial > 2 * sharp_partial
    mid = camera.project(np.array([[1.015, 1.0, 0.055]]))[0]
    u, v = mid.astype(int)
    window = chroma[v - 20 : v + 20, u - 25 : u + 25]
    ys, xs = np.nonzero(window > 40)
    centre_u = float(np.average(xs, weights=window[ys, xs])) + u - 25
    assert centre_u == pytest.approx(mid[0], abs=0.3)


def test_plate_colour_follows_the_lighting() -> None:
    level = make_level()
    camera = Camera(CameraSpec(noise_sigma=0.0, lighting_unevenness=1.0), level.arena)
    renderer = FrameRenderer(level, camera, np.random.default_rng(0))
    gains = []
    for pose in (Pose(0.3, 0.3, 0.0), Pose(1.2, 1.35, 0.0)):
        frame = renderer.render(pose).astype(int)
        u, v = camera.project(np.array([[pose.x, pose.y, 0.055]]))[0].astype(int)
        gains.append(frame[v, u, 1] / 140.0)
    assert gains[0] < gains[1]
    assert math.isfinite(gains[0])
