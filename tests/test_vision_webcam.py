"""The webcam preset's effects, the plate checks and the occluders."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np
import pytest

from sandbox.sensing.vision.camera import Camera, CameraSpec
from sandbox.sensing.vision.detect import PlateDetector
from sandbox.sensing.vision.effects import SensorFrame
from sandbox.sensing.vision.plate_check import PlateCheck
from sandbox.sensing.vision.render import FrameRenderer
from sandbox.sensing.vision.shapes import rocket_plate
from sandbox.world.level import Level, validate_level
from sandbox.world.types import Pose

POSE = Pose(1.2, 1.0, 0.4)


def make_level() -> Level:
    raw: dict[str, Any] = {
        "name": "webcam",
        "start": {"x_m": 1.2, "y_m": 1.35},
        "trajectory": {"kind": "line", "start_m": [1.2, 1.35]},
    }
    return validate_level(raw)


def renderer(**camera: Any) -> tuple[FrameRenderer, Camera, CameraSpec]:
    spec = CameraSpec(**camera)
    level = make_level()
    cam = Camera(spec, level.arena)
    return FrameRenderer(level, cam, np.random.default_rng(3)), cam, spec


def test_preset_fills_the_effects_and_fields_given_win() -> None:
    spec = CameraSpec(preset="webcam", jpeg_quality=50)
    assert spec.temporal_noise and spec.auto_exposure and spec.plate_checks
    assert spec.jpeg_quality == 50  # given in the level: kept
    assert spec.rolling_shutter_s > 0 and spec.shot_noise > 0
    ideal = CameraSpec()
    assert not ideal.webcam_effects and ideal.jpeg_quality == 0


def test_webcam_noise_is_fresh_over_the_whole_frame_and_ideal_is_frozen() -> None:
    # A static corner far from the robot: the webcam's temporal noise changes it every
    # frame; the ideal camera only renews noise where it redraws.
    corner = (slice(0, 40), slice(0, 40))
    for preset, changes in (("webcam", True), ("ideal", False)):
        r, _, _ = renderer(preset=preset)
        a = np.array(r.render(POSE, t=0.0)[corner])
        b = np.array(r.render(POSE, t=1 / 15)[corner])
        assert bool((a != b).any()) is changes


def test_a_region_made_alone_equals_the_same_region_of_the_whole_frame() -> None:
    # Noise is a function of the frame's offset and the pixel; JPEG works per 16 px block
    # (the region is grown to whole blocks): reading a region first changes nothing.
    r, _, _ = renderer(preset="webcam")
    frame = r.capture(POSE, t=0.0)
    assert isinstance(frame, SensorFrame)
    part = np.array(frame.region(203, 117, 251, 190))
    whole = frame.full()
    np.testing.assert_array_equal(part, whole[117:190, 203:251])


def test_brightness_follows_light_and_exposure_without_auto_gain() -> None:
    # I = b c with b = light_level x exposure / 0.02 s; noise and JPEG off to read b.
    quiet: dict[str, Any] = {"noise_sigma": 0.0, "motion_blur": False, "temporal_noise": True}
    base = renderer(**quiet)[0].render(None).astype(float).mean()
    half = renderer(light_level=0.5, **quiet)[0].render(None).astype(float).mean()
    shorter = renderer(exposure_s=0.01, **quiet)[0].render(None).astype(float).mean()
    assert half / base == pytest.approx(0.5, abs=0.01)
    assert shorter / base == pytest.approx(0.5, abs=0.01)


def test_auto_gain_brings_a_dim_scene_back_to_its_nominal_level() -> None:
    r, _, _ = renderer(preset="webcam", light_level=0.3)
    nominal = renderer(preset="webcam")[0].render(None).astype(float).mean()
    for k in range(30):
        frame = r.render(None, t=k / 15)
    assert r.auto_gain.gain == pytest.approx(1 / 0.3, rel=0.02)
    assert frame.astype(float).mean() == pytest.approx(nominal, rel=0.03)


@pytest.mark.parametrize(("adaptive", "found"), [(False, False), (True, True)])
def test_adaptive_threshold_detects_at_thirty_percent_light(adaptive: bool, found: bool) -> None:
    # 0.30 x the light with no gain: the plate's score is 0.3 x 255 = 77 < 0.35 x 255,
    # below the fixed presence threshold; the adaptive one sits on the frame's noise.
    r, cam, spec = renderer(light_level=0.3, temporal_noise=True, adaptive_threshold=adaptive)
    detector = PlateDetector(cam.model, spec, make_level().robot)
    detection = detector.detect(r.capture(POSE, t=0.0))
    assert (detection is not None) is found
    if detection is not None:
        assert math.hypot(detection.x_m - POSE.x, detection.y_m - POSE.y) < 0.01


def test_thin_prism_terms_move_points_by_their_equation() -> None:
    # x'' += s1 r^2 + s2 r^4, y'' += s3 r^2 + s4 r^4 (OpenCV's thin-prism model).
    s = (0.002, -0.001, 0.0015, 0.001)
    plain = Camera(CameraSpec(), None).model
    prism = Camera(CameraSpec(lens_thin_prism=s), None).model
    points = np.array([[0.3, 0.4, 0.0], [2.2, 2.5, 0.0]])
    norm = plain.to_camera(points)
    x, y = norm[:, 0] / norm[:, 2], norm[:, 1] / norm[:, 2]
    r2 = x * x + y * y
    f = 480.0
    shift = prism.project(points) - plain.project(points)
    np.testing.assert_allclose(shift[:, 0], f * (s[0] * r2 + s[1] * r2 * r2), atol=1e-9)
    np.testing.assert_allclose(shift[:, 1], f * (s[2] * r2 + s[3] * r2 * r2), atol=1e-9)
    # OpenCV's own 12-term projection agrees with the model's equations.
    cv = cv2.projectPoints(
        points, prism.rvec, prism.translation, prism.camera_matrix, prism.dist_coeffs
    )[0].reshape(-1, 2)
    np.testing.assert_allclose(cv, prism.project(points), atol=1e-6)


def test_plate_check_turns_a_flipped_heading_back() -> None:
    # The rocket is asymmetric: its outline turned by pi matches the blob clearly worse.
    r, cam, spec = renderer(noise_sigma=0.0, motion_blur=False)
    frame = np.array(r.render(POSE))
    plate = rocket_plate(make_level().robot)
    check = PlateCheck(cam.model, plate, spec.plate_height_m)
    score = cv2.subtract(frame[..., 2], frame[..., 0])
    mask = cv2.threshold(score, 128, 255, cv2.THRESH_BINARY)[1]
    area = float(cv2.countNonZero(mask))
    right = check.check(mask, (0, 0), (POSE.x, POSE.y, POSE.theta), area, 1.0)
    flipped = check.check(mask, (0, 0), (POSE.x, POSE.y, POSE.theta + math.pi), area, 1.0)
    assert right.valid and right.theta_rad == pytest.approx(POSE.theta)
    assert flipped.theta_rad == pytest.approx(POSE.theta + 2 * math.pi)


@pytest.mark.parametrize("fraction", [0.2, 0.35])
def test_covered_nose_is_flagged_not_flipped(fraction: float) -> None:
    occluder = {"kind": "plate_cover", "fraction": fraction}
    r, cam, spec = renderer(preset="webcam", occluders=(occluder,))
    detector = PlateDetector(cam.model, spec, make_level().robot)
    flips = 0
    accepted = 0
    for k in range(30):
        pose = Pose(1.2 + 0.01 * k, 1.0, 0.4 + 0.02 * k)
        d = detector.detect(r.capture(pose, t=k / 15))
        if d is not None and d.valid:
            accepted += 1
            flips += abs(math.remainder(d.theta_rad - pose.theta, 2 * math.pi)) > 0.5 * math.pi
    assert flips == 0
    if fraction >= 0.35:
        assert accepted == 0  # a third of the plate gone: the area check fails


def test_plate_cut_by_the_image_edge_is_reported_invalid() -> None:
    r, cam, spec = renderer(preset="webcam", position_x_m=2.2)
    # A pose whose plate is drawn across the image's right edge (some points beyond it).
    plate = r.shape.plate_slice
    edge = None
    for x in np.linspace(4.0, 5.0, 401):
        uv = r.project_robot(Pose(float(x), 1.35, 0.0))
        if uv is not None and uv[plate, 0].min() < cam.width - 4 < cam.width < uv[plate, 0].max():
            edge = Pose(float(x), 1.35, 0.0)
            break
    assert edge is not None
    detector = PlateDetector(cam.model, spec, make_level().robot)
    d = detector.detect(r.capture(edge, t=0.0))
    assert d is not None and not d.valid and "edge" in d.reason
