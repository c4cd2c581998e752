"""Vision in the control loop, the camera commands, and recorded video."""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from sandbox.cli.main import main
from sandbox.sim.runner import run_level
from sandbox.world.level import load_level
from tests.conftest import LEVELS


@pytest.fixture(scope="module")
def circle_vision() -> dict:
    level = load_level(LEVELS / "paper-circle-vision.toml")
    return run_level(level, plots=False).summary


def test_vision_circle_converges_within_its_criterion(circle_vision: dict) -> None:
    s = circle_vision
    assert s["sensor"] == "vision"
    assert s["passed"], s["criteria"]
    assert s["max_position_error_after_settle_m"] <= 0.02
    assert s["detection_rate"] == 1.0
    assert s["camera_frames"] == pytest.approx(60 * 15, abs=2)  # 15 fps for 60 s
    # the estimate is what the controller saw: a few mm to a cm behind the truth
    assert 0.0 < s["rms_vision_position_error_m"] < 0.02
    assert s["rms_vision_heading_error_rad"] < 0.05


def test_estimate_is_held_between_frames() -> None:
    level = load_level(LEVELS / "paper-circle-vision.toml")
    result = run_level(level, duration_s=3.0, plots=False)
    c = result.sim.log.columns()
    fresh = c["pose_fresh"] > 0.5
    assert 0.25 < fresh.mean() < 0.4  # 15 fps against 50 Hz control: 30 %
    held = ~fresh
    held[0] = False
    previous = np.roll(c["x_est"], 1)
    assert np.array_equal(c["x_est"][held], previous[held])


def test_latency_compensation_buys_accuracy() -> None:
    level = load_level(LEVELS / "paper-circle-vision.toml")
    plain = run_level(level, controller="icr-smc", plots=False).summary
    ahead = run_level(
        load_level(
            LEVELS / "paper-circle-vision.toml", ["sensor.camera.latency_compensation=true"]
        ),
        controller="icr-smc",
        plots=False,
    ).summary
    assert (
        ahead["max_position_error_after_settle_m"]
        < 0.5 * plain["max_position_error_after_settle_m"]
    )


def test_uncalibrated_camera_costs_centimetres(circle_vision: dict) -> None:
    level = load_level(LEVELS / "paper-circle-vision-uncalibrated.toml")
    s = run_level(level, plots=False).summary
    assert (
        s["max_position_error_after_settle_m"]
        > 3 * circle_vision["max_position_error_after_settle_m"]
    )


def test_robot_out_of_view_holds_the_estimate_and_flags_it() -> None:
    # Point the camera at empty floor next to the arena: the robot is never seen.
    level = load_level(
        LEVELS / "paper-circle-vision.toml",
        ["sensor.camera.position_x_m=9.0", "sensor.camera.calibration=none"],
    )
    result = run_level(level, controller="feedforward", duration_s=2.0, plots=False)
    s = result.summary
    assert s["error"] is None
    assert s["detection_rate"] == 0.0
    c = result.sim.log.columns()
    # from the first frame's release on (one frame of latency), the log says "not detected"
    released = c["t"] >= 1.0 / 15.0 + 1e-9
    assert np.all(c["detected"][released] == 0.0)
    assert np.all(c["x_est"] == c["x_est"][0])  # held at the start pose


def test_calibrate_then_reference_the_file_from_a_level(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = tmp_path / "cams" / "cal.json"
    assert main(["calibrate", "paper-circle-vision", "--out", str(cal)]) == 0
    out = capsys.readouterr().out
    assert "reprojection RMS" in out
    data = json.loads(cal.read_text())
    assert data["camera_matrix"][0][0] == pytest.approx(480.0, rel=0.01)
    assert data["dist_coeffs"][0] == pytest.approx(-0.25, abs=0.01)
    level_file = tmp_path / "mine.toml"
    # The ideal camera the 2 cm bound was set for: the file's plumbing is under test here,
    # not the webcam's effects (those have their own tests).
    level_file.write_text(
        (LEVELS / "paper-circle-vision.toml")
        .read_text()
        .replace('calibration = "auto"', 'calibration = "cams/cal.json"')
        .replace('preset = "webcam"', 'preset = "ideal"')
    )
    level = load_level(level_file)
    assert Path(level.sensor.camera.calibration) == cal
    s = run_level(level, duration_s=12.0, plots=False).summary
    assert s["max_vision_position_error_m"] < 0.02


def test_missing_calibration_file_is_a_clear_error(tmp_path: Path) -> None:
    level_file = tmp_path / "mine.toml"
    level_file.write_text(
        (LEVELS / "paper-circle-vision.toml")
        .read_text()
        .replace('calibration = "auto"', 'calibration = "nope.json"')
    )
    code = main(["run", str(level_file), "-q"])
    assert code == 2


def test_frames_writes_pngs_and_true_poses(tmp_path: Path) -> None:
    assert (
        main(["frames", "paper-circle-stones", "--out", str(tmp_path), "--duration", "2", "-q"])
        == 0
    )
    with (tmp_path / "frames.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 * 15 + 1
    image = cv2.imread(str(tmp_path / rows[-1]["file"]))
    assert image.shape == (480, 640, 3)
    times = [float(r["t_capture"]) for r in rows]
    assert all(b > a for a, b in itertools.pairwise(times))
    # Captured at k / fps and delivered one frame later (the level's camera: latency 1).
    assert times == [pytest.approx(k / 15) for k in range(len(rows))]
    assert [float(r["t_delivery"]) for r in rows] == [
        pytest.approx((k + 1) / 15) for k in range(len(rows))
    ]
    assert float(rows[0]["x"]) == pytest.approx(1.2)


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_video_is_written(suffix: str, tmp_path: Path) -> None:
    video = tmp_path / f"run{suffix}"
    code = main(
        [
            "run",
            "paper-circle",
            "--duration",
            "3",
            "-q",
            "--no-plots",
            "--out",
            str(tmp_path / "o"),
            "--video",
            str(video),
        ]
    )
    assert code in (0, 1)
    assert video.stat().st_size > 10_000
    if suffix == ".mp4":
        capture = cv2.VideoCapture(str(video))
        assert capture.get(cv2.CAP_PROP_FRAME_COUNT) == pytest.approx(3 * 15 + 1, abs=1)
    else:
        from PIL import Image

        with Image.open(video) as gif:
            assert gif.n_frames == 31  # 10 frames/s over 3 s, and the one at t = 0


def test_bad_video_suffix_exits_2(tmp_path: Path) -> None:
    assert (
        main(
            [
                "run",
                "paper-circle",
                "--duration",
                "1",
                "-q",
                "--out",
                str(tmp_path),
                "--video",
                str(tmp_path / "run.avi"),
            ]
        )
        == 2
    )
