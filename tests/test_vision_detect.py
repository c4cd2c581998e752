"""Plate detection accuracy over the arena, unwrapping, and frames without the robot.

The accuracy goals: after calibration, with noise off, position error <= 2 mm
and heading error <= 1 degree. Run with ``-s`` to see the measured figures.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from sandbox.sensing.vision.calibration import Calibration, calibrate
from sandbox.sensing.vision.camera import Camera, CameraModel, CameraSpec
from sandbox.sensing.vision.detect import HeadingUnwrapper, PlateDetector, annotate
from sandbox.sensing.vision.render import FrameRenderer
from sandbox.world.level import Level, validate_level
from sandbox.world.types import Pose, wrap_angle

QUIET = CameraSpec(noise_sigma=0.0, motion_blur=False)


def make_level() -> Level:
    raw: dict[str, Any] = {
        "name": "vision",
        "start": {"x_m": 1.2, "y_m": 1.35},
        "trajectory": {"kind": "line", "start_m": [1.2, 1.35]},
        "stones": [
            {"kind": "bump", "x_m": 0.8, "y_m": 0.9},
            {"kind": "rock", "x_m": 1.9, "y_m": 2.3},
        ],
    }
    return validate_level(raw)


@pytest.fixture(scope="module")
def calibration() -> Calibration:
    # The calibration sees the camera's default sensor noise, as a real one would.
    return calibrate(CameraSpec(), np.random.default_rng(0))


def poses_over_the_arena(n: int, seed: int) -> list[Pose]:
    """A grid over the arena (robot fully inside the walls) with random headings."""
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n))
    xs = np.linspace(0.15, 2.25, side)
    ys = np.linspace(0.15, 2.55, side)
    grid = [(x, y) for x in xs for y in ys][:n]
    return [Pose(x, y, float(rng.uniform(-math.pi, math.pi))) for x, y in grid]


def errors(
    spec: CameraSpec, model: CameraModel | None, n: int = 300
) -> tuple[np.ndarray, np.ndarray]:
    level = make_level()
    camera = Camera(spec, level.arena)
    renderer = FrameRenderer(level, camera, np.random.default_rng(1))
    detector = PlateDetector(
        model if model is not None else camera.nominal_model, spec, level.robot
    )
    pos, head = [], []
    for pose in poses_over_the_arena(n, seed=2):
        found = detector.detect(renderer.render(pose))
        assert found is not None, pose
        pos.append(math.hypot(found.x_m - pose.x, found.y_m - pose.y))
        head.append(abs(wrap_angle(found.theta_rad - pose.theta)))
    return np.array(pos) * 1000.0, np.degrees(np.array(head))


def report(label: str, pos_mm: np.ndarray, head_deg: np.ndarray) -> None:
    print(
        f"\n{label}: position error [mm] rms {np.sqrt(np.mean(pos_mm**2)):.3f} "
        f"p95 {np.percentile(pos_mm, 95):.3f} max {pos_mm.max():.3f}; "
        f"heading error [deg] rms {np.sqrt(np.mean(head_deg**2)):.3f} "
        f"p95 {np.percentile(head_deg, 95):.3f} max {head_deg.max():.3f}"
    )


def test_accuracy_noise_off_after_calibration_meets_the_goals(calibration: Calibration) -> None:
    pos, head = errors(QUIET, calibration.model())
    report("noise off, calibrated, 300 poses", pos, head)
    assert pos.max() <= 2.0
    assert head.max() <= 1.0


def test_accuracy_noise_on_after_calibration(calibration: Calibration) -> None:
    default = CameraSpec(motion_blur=False)
    pos, head = errors(default, calibration.model())
    report(f"noise {default.noise_sigma} grey levels, calibrated", pos, head)
    heavy = CameraSpec(motion_blur=False, noise_sigma=8.0, optics_blur_sigma_px=0.8)
    pos_h, head_h = errors(heavy, calibration.model())
    report("noise 8 grey levels + 0.8 px optics blur, calibrated", pos_h, head_h)
    # Sanity bounds only (the figures are the result): millimetres and a degree or two.
    assert pos.max() < 5.0 and head.max() < 3.0
    assert pos_h.max() < 10.0 and head_h.max() < 5.0


def test_the_papers_farthest_point_heading(calibration: Calibration) -> None:
    spec = CameraSpec(noise_sigma=0.0, motion_blur=False, heading_method="farthest")
    pos, head = errors(spec, calibration.model())
    report("noise off, calibrated, farthest-point heading (the paper's)", pos, head)
    # Pixel-quantised: a nose ~15 px from the centroid gives a few degrees at worst.
    assert head.max() < 6.0


def test_uncalibrated_errors_are_centimetres() -> None:
    pos, head = errors(QUIET, None, n=100)
    report("noise off, uncalibrated (nominal pinhole, no distortion)", pos, head)
    assert pos.max() > 20.0  # the default k1 = -0.25 moves the arena's edges by centimetres


def test_unwrapper_follows_several_turns() -> None:
    truth = np.linspace(-0.5, 5 * 2 * math.pi, 400)  # five turns, steps well below pi
    unwrap = HeadingUnwrapper(truth[0])
    out = [unwrap.update(wrap_angle(t)) for t in truth]
    np.testing.assert_allclose(out, truth, atol=1e-9)
    back = [unwrap.update(wrap_angle(t)) for t in truth[::-1]]
    np.testing.assert_allclose(back, truth[::-1], atol=1e-9)


def test_detected_heading_unwraps_across_pi_over_several_turns(calibration: Calibration) -> None:
    level = make_level()
    camera = Camera(QUIET, level.arena)
    renderer = FrameRenderer(level, camera, np.random.default_rng(1))
    detector = PlateDetector(calibration.model(), QUIET, level.robot)
    truth = np.linspace(math.pi - 0.3, math.pi - 0.3 - 3 * 2 * math.pi, 200)  # three turns cw
    unwrap = HeadingUnwrapper(truth[0])
    for theta in truth:
        found = detector.detect(renderer.render(Pose(1.0, 1.2, float(theta))))
        assert found is not None
        assert -math.pi <= found.theta_rad < math.pi
        assert unwrap.update(found.theta_rad) == pytest.approx(theta, abs=math.radians(1.0))


def test_no_robot_in_view_is_not_detected_then_found_again() -> None:
    level = make_level()
    camera = Camera(CameraSpec(), level.arena)
    renderer = FrameRenderer(level, camera, np.random.default_rng(1))
    detector = PlateDetector(camera.model, camera.spec, level.robot)
    assert detector.detect(renderer.render(None)) is None
    assert detector.detect(renderer.render(Pose(-3.0, 1.0, 0.0))) is None  # out of view
    assert detector.detect(renderer.render(Pose(2.33, 1.0, 0.0))) is not None  # at the wall
    # Cut by the image's bottom edge: not detected rather than a wrong centroid.
    edge = camera.model.pixels_to_plane(np.array([[320.0, 479.0]]), camera.spec.plate_height_m)
    cut = renderer.render(Pose(float(edge[0, 0]), float(edge[0, 1]), 0.0))
    assert detector.detect(cut) is None
    first = detector.detect(renderer.render(Pose(1.0, 1.0, 0.5)))
    assert first is not None and first.full_search
    near = detector.detect(renderer.render(Pose(1.01, 1.0, 0.52)))
    assert near is not None and not near.full_search  # tracked in its region of interest
    far = detector.detect(renderer.render(Pose(2.0, 2.2, 0.52)))  # jumped: full search
    assert far is not None and far.full_search
    assert far.x_m == pytest.approx(2.0, abs=0.1)


def test_an_empty_frame_does_not_crash_the_detector() -> None:
    level = make_level()
    camera = Camera(CameraSpec(), level.arena)
    detector = PlateDetector(camera.model, camera.spec, level.robot)
    assert detector.detect(np.zeros((480, 640, 3), np.uint8)) is None
    assert detector.detect(np.full((480, 640, 3), 255, np.uint8)) is None


def test_annotate_draws_on_a_copy() -> None:
    level = make_level()
    camera = Camera(CameraSpec(), level.arena)
    renderer = FrameRenderer(level, camera, np.random.default_rng(1))
    detector = PlateDetector(camera.model, camera.spec, level.robot)
    frame = renderer.render(Pose(1.0, 1.0, 0.5)).copy()
    found = detector.detect(frame)
    drawn = annotate(frame, found, camera.model, camera.spec.plate_height_m)
    assert drawn.shape == frame.shape and not np.array_equal(drawn, frame)
    blank = annotate(frame, None, camera.model, camera.spec.plate_height_m)
    assert not np.array_equal(blank, frame)
