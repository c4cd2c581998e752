"""The command line as a user meets it: exit codes, outputs, one-line errors."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sandbox.cli.main import main
from tests.conftest import ROOT

REQUIRED_SUMMARY_KEYS = {
    "level",
    "controller",
    "backend",
    "seed",
    "duration_s",
    "physics_steps",
    "wall_time_s",
    "max_position_error_m",
    "rms_position_error_m",
    "max_position_error_after_settle_m",
    "rms_heading_error_rad",
    "final_position_error_m",
    "settle_time_s",
    "passed",
}


def run_cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "sandbox", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_end_to_end_run_writes_every_output(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = run_cli(
        "run",
        "levels/paper-line.toml",
        "--backend",
        "kinematic",
        "--duration",
        "12",
        "--out",
        str(out),
        "--seed",
        "1",
    )
    assert proc.returncode in (0, 1), proc.stderr
    for name in ("log.csv", "summary.json", "trajectory.png", "errors.png"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary.keys() >= REQUIRED_SUMMARY_KEYS
    assert summary["physics_steps"] == 12 * 100  # 12 s at the level's 100 Hz
    assert summary["seed"] == 1
    assert (proc.returncode == 0) == summary["passed"]
    header = (out / "log.csv").read_text().splitlines()[0].split(",")
    for column in (
        "t",
        "x",
        "y",
        "theta",
        "x_est",
        "x_ref",
        "e1",
        "e2",
        "e3",
        "wl_cmd",
        "wr_cmd",
        "wl",
        "wr",
        "u",
        "v",
        "r",
        "driver",
    ):
        assert column in header
    assert len((out / "log.csv").read_text().splitlines()) == 1 + 12 * 50
    assert "position error" in proc.stdout


def test_failed_criteria_exit_1(tmp_path: Path) -> None:
    """Feedforward lags the line by u_d times the wheel loop's delay.

    The loop W += a (W_cmd - W) per physics step dt, the position following the updated
    speed, falls behind by dt (1 - a) / a = tau - dt / 2 to first order: 8 cm/s x 75 ms
    = 6.0 mm at 100 Hz.
    """
    code = main(
        [
            "run",
            "paper-line",
            "--backend",
            "kinematic",
            "--duration",
            "11",
            "-q",
            "--controller",
            "feedforward",
            "--no-plots",
            "--out",
            str(tmp_path),
            "--set",
            "criteria.max_position_error_after_settle_m=0.005",
        ]
    )
    assert code == 1
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["passed"] is False
    dt = 0.01
    a = 1.0 - math.exp(-dt / 0.08)
    assert summary["max_position_error_after_settle_m"] == pytest.approx(
        0.08 * dt * (1.0 - a) / a, rel=0.02
    )


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["run", "no-such-level"], "no such level file or shipped level"),
        (["run", "paper-line", "--set", "robot.mass_kg=-1"], "robot.mass_kg: Input should be"),
        (["run", "paper-line", "--set", "robot.masss=1"], "robot.masss: unknown key"),
        (["run", "paper-line", "--controller", "feedfoward"], "did you mean 'feedforward'"),
        (["run", "paper-line", "--backend", "physix"], "unknown backend 'physix'"),
        (["run", "paper-line", "--param", "gain=2"], "parameter 'gain': unknown parameter"),
    ],
)
def test_bad_input_is_one_line_exit_2(args: list[str], expected: str, tmp_path: Path) -> None:
    proc = run_cli(*args, "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert expected in lines[0]


def test_a_centre_of_mass_off_the_support_names_the_level_file() -> None:
    proc = run_cli("run", "levels/paper-line.toml", "--set", "robot.com_offset_x_m=0.04")
    assert proc.returncode == 2
    assert proc.stderr.startswith(
        "skidsteer: error: levels/paper-line.toml: robot.com_offset_x_m: "
    )
    assert "outside the tracks' support" in proc.stderr


def test_identify_fits_at_a_chosen_speed_and_rejects_a_bad_one(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["identify", "--speed", "0.05"]) == 0
    assert "chi" in capsys.readouterr().out
    proc = run_cli("identify", "--speed", "1.0")
    assert proc.returncode == 2
    assert proc.stderr.startswith("skidsteer: error: --speed: ")


def test_identify_prints_the_icrs(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["identify", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"y_icr_left_m", "y_icr_right_m", "x_icr_v_m", "chi"} <= data.keys()
    assert data["y_icr_left_m"] > 0.0475 and data["y_icr_right_m"] < -0.0475  # outside
    assert data["chi"] == pytest.approx((data["y_icr_left_m"] - data["y_icr_right_m"]) / 0.095)
    # The map: every speed x radius, chi within a few per cent of the fit's.
    assert len(data["map"]) == 12
    assert all(abs(row["chi"] / data["chi"] - 1.0) < 0.05 for row in data["map"])
    # Each turn direction on its own: the RP6 is symmetric, so a right turn is a left
    # turn in the mirror (y_ICRl of one is -y_ICRr of the other).
    left, right = data["left_turns"], data["right_turns"]
    assert left["y_icr_left_m"] == pytest.approx(-right["y_icr_right_m"], rel=1e-9)
    assert left["y_icr_right_m"] == pytest.approx(-right["y_icr_left_m"], rel=1e-9)


def test_bad_level_file_names_file_and_key(tmp_path: Path) -> None:
    level = tmp_path / "broken.toml"
    level.write_text(
        (ROOT / "levels" / "paper-line.toml")
        .read_text()
        .replace("speed_mps = 0.08", "speed_mps = -0.08")
    )
    proc = run_cli("run", str(level))
    assert proc.returncode == 2
    assert f"{level}: trajectory.speed_mps: Input should be greater than 0" in proc.stderr


def test_schema_is_json_schema(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"] == "Level"
    assert {"robot", "trajectory", "stones", "criteria"} <= schema["properties"].keys()
    assert schema["additionalProperties"] is False


def test_list_shows_levels_controllers_backends(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for word in ("paper-circle", "spline-rocks", "feedforward", "physics", "kinematic"):
        assert word in out


@pytest.mark.parametrize("command", ["run", "list", "schema", "identify"])
def test_every_subcommand_has_help(command: str) -> None:
    proc = run_cli(command, "--help")
    assert proc.returncode == 0
    assert "usage: skidsteer" in proc.stdout
