"""The vision sensor's timing: 15 fps frames, one frame of latency, held in between."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from sandbox.backends import RobotState
from sandbox.sensing.pose import PoseSensor, SensorReading
from sandbox.sensing.vision.calibration import Calibration, calibrate
from sandbox.sensing.vision.camera import CameraSpec
from sandbox.sensing.vision.sensor import ConstantVelocityCompensator, VisionSensor, advance_pose
from sandbox.world.level import Level, validate_level
from sandbox.world.types import Pose, Twist, WheelSpeeds

CONTROL_HZ = 50.0
TWIST = Twist(0.2, 0.0, 0.6)  # 0.2 m/s forward, turning left
START = Pose(0.9, 0.8, 0.2)


def make_level() -> Level:
    raw: dict[str, Any] = {
        "name": "vision",
        "start": {"x_m": START.x, "y_m": START.y, "theta_deg": math.degrees(START.theta)},
        "trajectory": {"kind": "line", "start_m": [START.x, START.y]},
    }
    return validate_level(raw)


@pytest.fixture(scope="module")
def calibration() -> Calibration:
    return calibrate(CameraSpec(), np.random.default_rng(0), n_views=12)


def truth(t: float, start: Pose = START, twist: Twist = TWIST) -> Pose:
    return advance_pose(start, twist, t)


def run(
    sensor: PoseSensor, seconds: float, twist: Twist = TWIST
) -> list[tuple[float, SensorReading]]:
    sensor.reset(START)
    out = []
    for n in range(round(seconds * CONTROL_HZ) + 1):
        t = n / CONTROL_HZ
        state = RobotState(t, truth(t, START, twist), twist, WheelSpeeds(0.0, 0.0))
        out.append((t, sensor.measure(state, [])))
    return out


def test_it_is_a_pose_sensor() -> None:
    sensor: PoseSensor = VisionSensor(make_level(), CameraSpec(), np.random.default_rng(0), None)
    assert hasattr(sensor, "measure") and hasattr(sensor, "reset")


def test_frames_at_15_fps_measurements_one_frame_late_held_in_between(
    calibration: Calibration,
) -> None:
    spec = CameraSpec(motion_blur=False)
    sensor = VisionSensor(make_level(), spec, np.random.default_rng(0), calibration)
    readings = run(sensor, 1.0)
    assert sensor.frames_captured == 16  # k / 15 <= 1 s for k = 0..15
    fresh_times = [t for t, r in readings if r.fresh]
    # Frame k is taken at k/15 s and released at (k + 1)/15 s: the first control step
    # at or after it.
    expected = [math.ceil((k + 1) / 15 * CONTROL_HZ - 1e-6) / CONTROL_HZ for k in range(15)]
    assert fresh_times == pytest.approx(expected)
    previous = START
    k = 0
    for t, reading in readings:
        assert reading.detected
        if reading.fresh:
            captured = truth(k / 15)
            assert math.hypot(reading.pose.x - captured.x, reading.pose.y - captured.y) < 2e-3
            assert reading.pose.theta == pytest.approx(captured.theta, abs=math.radians(1.0))
            # One frame old: the robot has moved on by about 0.2 m/s x 67 ms.
            now = truth(t)
            assert math.hypot(reading.pose.x - now.x, reading.pose.y - now.y) > 0.01
            k += 1
        else:
            assert reading.pose == previous  # held
        previous = reading.pose
    assert sensor.last_frame is not None and sensor.last_frame.shape == (480, 640, 3)


def test_zero_latency_releases_at_capture(calibration: Calibration) -> None:
    spec = CameraSpec(motion_blur=False, latency_frames=0)
    sensor = VisionSensor(make_level(), spec, np.random.default_rng(0), calibration)
    readings = run(sensor, 0.5)
    fresh = [(t, r) for t, r in readings if r.fresh]
    expected = [math.ceil(k / 15 * CONTROL_HZ - 1e-6) / CONTROL_HZ for k in range(8)]
    assert [t for t, _ in fresh] == pytest.approx(expected)
    for k, (_, reading) in enumerate(fresh):
        captured = truth(k / 15)
        assert math.hypot(reading.pose.x - captured.x, reading.pose.y - captured.y) < 2e-3


def test_motion_blur_measures_mid_exposure(calibration: Calibration) -> None:
    spec = CameraSpec(motion_blur=True, exposure_s=1 / 15, noise_sigma=0.0)
    sensor = VisionSensor(make_level(), spec, np.random.default_rng(0), calibration)
    fresh = [r for _, r in run(sensor, 0.7) if r.fresh]
    for k, reading in enumerate(fresh[1:], start=1):
        mid = truth(k / 15 - spec.exposure_s / 2)
        assert math.hypot(reading.pose.x - mid.x, reading.pose.y - mid.y) < 2.5e-3
        end = truth(k / 15)
        assert math.hypot(reading.pose.x - end.x, reading.pose.y - end.y) > 4e-3


def test_not_detected_holds_the_last_estimate(calibration: Calibration) -> None:
    spec = CameraSpec(motion_blur=False)
    sensor = VisionSensor(make_level(), spec, np.random.default_rng(0), calibration)
    sensor.reset(START)
    readings = []
    for n in range(60):
        t = n / CONTROL_HZ
        pose = Pose(-3.0, 1.0, 0.0) if 20 <= n < 40 else truth(t)  # out of view in between
        readings.append(sensor.measure(RobotState(t, pose, TWIST, WheelSpeeds(0, 0)), []))
    lost = [r for r in readings[25:42]]
    assert any(not r.detected for r in lost)
    held = [r.pose for r in lost if not r.detected]
    assert all(p == held[0] for p in held)
    assert all(not r.fresh for r in lost if not r.detected)
    assert readings[-1].detected
    assert readings[-1].pose.x > 0.5  # found again after a full-frame search


def test_heading_is_unwrapped_over_several_turns(calibration: Calibration) -> None:
    spin = Twist(0.0, 0.0, 3.0)  # ~0.2 rad per frame, 3 turns in ~6.3 s
    start = Pose(1.2, 1.3, 3.0)
    sensor = VisionSensor(
        make_level(), CameraSpec(motion_blur=False), np.random.default_rng(0), calibration
    )
    sensor.reset(start)
    k = 0
    last = None
    for n in range(round(6.5 * CONTROL_HZ)):
        t = n / CONTROL_HZ
        state = RobotState(t, truth(t, start, spin), spin, WheelSpeeds(0, 0))
        reading = sensor.measure(state, [])
        if reading.fresh:
            expected = truth(k / 15, start, spin).theta
            assert reading.pose.theta == pytest.approx(expected, abs=math.radians(1.0))
            k += 1
            last = reading.pose.theta
    assert last is not None and last > start.theta + 3 * 2 * math.pi - 1.0


def test_reset_continues_an_unwrapped_heading(calibration: Calibration) -> None:
    sensor = VisionSensor(
        make_level(), CameraSpec(motion_blur=False), np.random.default_rng(0), calibration
    )
    start = Pose(1.0, 1.0, 7.0)  # already past 2 pi
    sensor.reset(start)
    still = Twist(0.0, 0.0, 0.0)
    for n in range(10):
        reading = sensor.measure(RobotState(n / CONTROL_HZ, start, still, WheelSpeeds(0, 0)), [])
    assert reading.fresh or reading.detected
    assert reading.pose.theta == pytest.approx(7.0, abs=math.radians(1.0))


def test_same_seed_same_readings_and_frames() -> None:
    outs = []
    for _ in range(2):
        sensor = VisionSensor(make_level(), CameraSpec(), np.random.default_rng(4), None)
        readings = run(sensor, 0.5)
        frame = sensor.last_frame
        assert frame is not None
        outs.append(([r for _, r in readings], frame.tobytes()))
    assert outs[0] == outs[1]


def test_latency_compensation_shrinks_the_lag(calibration: Calibration) -> None:
    plain = VisionSensor(
        make_level(), CameraSpec(motion_blur=False), np.random.default_rng(0), calibration
    )
    spec = CameraSpec(motion_blur=False, latency_compensation=True)
    compensated = VisionSensor(make_level(), spec, np.random.default_rng(0), calibration)
    assert isinstance(compensated.compensator, ConstantVelocityCompensator)

    def mean_error(readings: list[tuple[float, SensorReading]]) -> float:
        errs = [math.hypot(r.pose.x - truth(t).x, r.pose.y - truth(t).y) for t, r in readings[20:]]
        return float(np.mean(errs))

    lag = mean_error(run(plain, 1.5))
    assert mean_error(run(compensated, 1.5)) < 0.25 * lag


def test_sensor_uses_the_calibration_file_auto_or_none(
    calibration: Calibration, tmp_path: Any
) -> None:
    path = tmp_path / "cam.json"
    calibration.save(path)
    sensor = VisionSensor(
        make_level(), CameraSpec(calibration=str(path)), np.random.default_rng(0), None
    )
    assert sensor.calibration == calibration
    uncalibrated = VisionSensor(
        make_level(), CameraSpec(calibration="none"), np.random.default_rng(0), None
    )
    assert uncalibrated.calibration is None
    auto = VisionSensor(make_level(), CameraSpec(), np.random.default_rng(0), None)
    assert auto.calibration is not None
    assert auto.calibration.rms_px < 0.5


def test_render_a_frame_for_a_given_pose() -> None:
    sensor = VisionSensor(make_level(), CameraSpec(), np.random.default_rng(0), None)
    assert sensor.last_frame is None
    frame = sensor.render(Pose(1.0, 1.0, 0.0))
    assert frame.shape == (480, 640, 3) and frame.flags.writeable
    assert sensor.last_frame is not None
