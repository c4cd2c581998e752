"""Bad input of every kind is one line and exit code 2; levels are data; reruns from a
summary; the streamed log equals the in-memory one."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sandbox.cli import main
from sandbox.sim.log import COLUMNS, RunLog
from sandbox.sim.metrics import tracking_metrics
from sandbox.world.level import Criteria

ROOT = Path(__file__).resolve().parent.parent
LINE = str(ROOT / "levels" / "paper-line.toml")


def run_cli(argv: list[str], capsys: Any) -> tuple[int, str]:
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


BAD = [
    # (argv, what the one line must name)
    (["run", LINE, "--seed", "-1"], "--seed"),
    (["run", LINE, "--duration", "nan"], "--duration"),
    (["run", LINE, "--duration", "-1"], "--duration"),
    (["run", LINE, "--duration", "0"], "--duration"),
    (["run", LINE, "--duration", "1e9"], "--duration"),
    (["sweep", LINE, "--first-seed", "-1"], "--first-seed"),
    (["compare", LINE, "-c", "smc1", "--seeds", "-1"], "--seeds"),
    (["compare", LINE, "-c", "smc1", "--seeds", "0"], "--seeds"),
    (["run", LINE, "--set", "timing.physics_hz=1e308"], "timing.physics_hz"),
    (["run", LINE, "--set", "timing.physics_hz=1e12"], "timing.physics_hz"),
    (["run", LINE, "--set", "robot.mass_kg=1e308"], "robot.mass_kg"),
    (["run", LINE, "--set", "robot.mass_kg=true"], "robot.mass_kg"),
    (["run", LINE, "--set", "trajectory.speed_mps=inf"], "trajectory.speed_mps"),
    (["run", LINE, "--set", "timing.duration_s=1e9"], "timing.duration_s"),
    (
        ["run", LINE, "--set", "trajectory={kind='spline', waypoints_m=[[1, 1], [1, 1]]}"],
        "trajectory",
    ),
    (["run", LINE, "--set", "stones=[{kind='rock', x_m=0.45, y_m=0.5}]"], "start"),
    (["run", LINE, "--set", "start.x_m=0.01"], "start"),
    (["run", LINE, "--set", "controller.name='/some/dir/evil.py:Evil'"], "controller.name"),
    (["run", LINE, "--set", "controller.name='os:system'"], "controller.name"),
]


@pytest.mark.parametrize(("argv", "names"), BAD)
def test_bad_input_is_one_line_and_exit_2(argv: list[str], names: str, capsys: Any) -> None:
    code, err = run_cli(argv, capsys)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert names in err


def test_out_under_a_file_is_refused_before_the_run(tmp_path: Path, capsys: Any) -> None:
    (tmp_path / "file").write_text("x")
    code, err = run_cli(["run", LINE, "-q", "-o", str(tmp_path / "file" / "sub")], capsys)
    assert code == 2 and "--out" in err and "lies under the file" in err


def test_a_level_name_cannot_escape_the_runs_folder(
    tmp_path: Path, monkeypatch: Any, capsys: Any
) -> None:
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    code, _ = run_cli(
        [
            "run",
            LINE,
            "-q",
            "--no-plots",
            "-b",
            "kinematic",
            "--duration",
            "0.2",
            "--set",
            "name='../../escaped'",
        ],
        capsys,
    )
    assert code == 1  # ran (0.2 s cannot settle)
    assert [p.name for p in (tmp_path / "work" / "runs").iterdir()] == ["escaped-smc1-kinematic"]
    assert not (tmp_path / "escaped-smc1-kinematic").exists()


def test_level_file_controller_must_not_be_code(tmp_path: Path, capsys: Any) -> None:
    evil = tmp_path / "evil.py"
    marker = tmp_path / "ran"
    evil.write_text(f"open({str(marker)!r}, 'w').close()\nclass Evil: pass\n")
    level = tmp_path / "lvl.toml"
    level.write_text(Path(LINE).read_text().replace('name = "smc1"', f'name = "{evil}:Evil"'))
    code, err = run_cli(["run", str(level), "-q"], capsys)
    assert code == 2 and "controller.name" in err and "--controller" in err
    assert not marker.exists()  # the file was never imported


def test_compare_crash_exits_3_and_says_why(tmp_path: Path, capsys: Any) -> None:
    plugin = tmp_path / "bad.py"
    plugin.write_text(
        "class Boom:\n"
        "    def reset(self, spec, rng):\n        pass\n"
        "    def control(self, obs):\n        raise RuntimeError('kaput')\n"
    )
    out = tmp_path / "cmp"
    code, err = run_cli(
        [
            "compare",
            LINE,
            "-c",
            f"{plugin}:Boom",
            "-b",
            "kinematic",
            "-q",
            "--set",
            "timing.duration_s=0.5",
            "-o",
            str(out),
        ],
        capsys,
    )
    assert code == 3 and "kaput" in err
    assert "kaput" in (out / "comparison.md").read_text()


def test_rerun_from_summary_is_bit_identical(tmp_path: Path, capsys: Any) -> None:
    first, again = tmp_path / "a", tmp_path / "b"
    code = main(
        [
            "run",
            LINE,
            "-q",
            "--no-plots",
            "-b",
            "kinematic",
            "--duration",
            "3",
            "--seed",
            "5",
            "--set",
            "robot.mu_lat=0.7",
            "-p",
            "k0=30",
            "-o",
            str(first),
        ]
    )
    assert code in (0, 1)
    summary = json.loads((first / "summary.json").read_text())
    assert summary["overrides"] == ["robot.mu_lat=0.7"]
    assert summary["level_resolved"]["robot"]["mu_lat"] == 0.7
    assert summary["controller_spec"] == "smc1"
    assert summary["controller_params"]["k0"] == 30 and "k1" in summary["controller_params"]
    assert summary["package_version"]
    assert (
        main(["run", "--from", str(first / "summary.json"), "-q", "--no-plots", "-o", str(again)])
        == code
    )
    assert (first / "log.csv").read_bytes() == (again / "log.csv").read_bytes()
    rerun = json.loads((again / "summary.json").read_text())
    for key in (
        "level_resolved",
        "controller_params",
        "seed",
        "backend",
        "duration_s",
        "max_position_error_m",
        "rms_position_error_m",
        "passed",
    ):
        assert rerun[key] == summary[key]


def test_streamed_log_equals_the_in_memory_one(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    rows = [tuple(float(v) for v in r) for r in rng.normal(size=(1000, len(COLUMNS)))]
    rows = [(0.02 * i, *r[1:]) for i, r in enumerate(rows)]
    small = RunLog(chunk_rows=64)  # spills to its file 15 times
    whole = RunLog(chunk_rows=10**6)  # never spills
    small.stream_csv(tmp_path / "streamed.csv")
    for i, row in enumerate(rows):
        driver = "keyboard" if i % 7 == 0 else "controller"
        small.append(row, driver)
        whole.append(row, driver)
    small.write_csv(tmp_path / "streamed.csv")
    whole.write_csv(tmp_path / "whole.csv")
    assert (tmp_path / "streamed.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()
    assert np.array_equal(small.array(), np.asarray(rows))
    assert small.drivers == whole.drivers
    criteria = Criteria()
    assert tracking_metrics(small.columns(), criteria) == tracking_metrics(
        whole.columns(), criteria
    )


def test_a_reference_that_leaves_the_arena_is_a_warning(tmp_path: Path, capsys: Any) -> None:
    # the line starts at (0.4, 0.5) heading 50 deg at 8 cm/s: it reaches y = 2.7 m (the
    # far wall) after (2.7 - 0.5) / (0.08 sin 50 deg) = 35.9 s, so 40 s leave the arena
    code, err = run_cli(
        [
            "run",
            LINE,
            "-q",
            "--no-plots",
            "-b",
            "kinematic",
            "--duration",
            "40",
            "-o",
            str(tmp_path / "r"),
        ],
        capsys,
    )
    assert code in (0, 1)  # it ran
    assert "warning" in err and "trajectory" in err and "leaves" in err
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert len(summary["warnings"]) == 1
    code, err = run_cli(
        [
            "run",
            LINE,
            "-q",
            "--no-plots",
            "-b",
            "kinematic",
            "--duration",
            "30",
            "-o",
            str(tmp_path / "s"),
        ],
        capsys,
    )
    assert "warning" not in err  # 30 s: y = 0.5 + 0.08 * 30 * sin 50 deg = 2.34 m, inside


def test_unreachable_ray_address_is_one_line_and_exit_2(tmp_path: Path, capsys: Any) -> None:
    # port 1 on the loopback: nothing listens there, the connection is refused at once
    out = tmp_path / "sweep"
    code, err = run_cli(
        [
            "sweep",
            LINE,
            "-b",
            "kinematic",
            "-q",
            "--executor",
            "ray",
            "--ray-address",
            "ray://127.0.0.1:1",
            "--ray-timeout",
            "5",
            "-o",
            str(out),
        ],
        capsys,
    )
    assert code == 2 and err.count("\n") == 1
    assert "--ray-address" in err and "cannot reach 127.0.0.1:1" in err
    assert not (out / "sweep.csv").exists()  # no empty table left behind


def test_ray_connection_that_hangs_gives_up_after_the_timeout(monkeypatch: Any) -> None:
    import threading

    import ray

    from sandbox.tools.sweep import cluster
    from sandbox.world.errors import SweepError

    release = threading.Event()
    monkeypatch.setattr(cluster, "probe", lambda address, timeout_s: None)
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", lambda **kwargs: release.wait(30))
    try:
        with pytest.raises(SweepError, match=r"did not connect within 0\.2 s"):
            cluster.connect_ray("ray://head.example:10001", 0.2)
    finally:
        release.set()


def test_ray_runtime_env_carries_the_package() -> None:
    import controllers
    import sandbox
    from sandbox.tools.sweep.cluster import runtime_env

    env = runtime_env()
    assert env["py_modules"] == [
        str(Path(sandbox.__file__).parent),
        str(Path(controllers.__file__).parent),
    ]
    assert any(r.startswith("pymunk") for r in env["pip"])
    assert not any("extra ==" in r for r in env["pip"])  # no test or docs extras


@pytest.mark.parametrize(("value", "problem"), [("inf", "finite"), ("true", "boolean")])
def test_controller_parameters_are_finite_numbers(value: str, problem: str, capsys: Any) -> None:
    code, err = run_cli(["run", LINE, "-q", "-p", f"k0={value}"], capsys)
    assert code == 2 and "'k0'" in err and problem in err


def test_summary_records_parameters_kept_outside_self_params(tmp_path: Path) -> None:
    plugin = tmp_path / "law.py"
    plugin.write_text(
        "from pydantic import BaseModel\n"
        "from sandbox.world.types import WheelSpeeds\n"
        "class Law:\n"
        "    class Params(BaseModel):\n"
        "        gain: float = 2.0\n"
        "        mode: str = 'a'\n"
        "    def __init__(self, p):\n        self._gain = p.gain\n"
        "    def reset(self, spec, rng):\n        pass\n"
        "    def control(self, obs):\n        return WheelSpeeds(self._gain, self._gain)\n"
    )
    out = tmp_path / "r"
    args = ["run", LINE, "-q", "--no-plots", "-b", "kinematic", "--duration", "0.5"]
    main([*args, "-c", f"{plugin}:Law", "-p", "gain=3.5", "-o", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller_params"] == {"gain": 3.5, "mode": "a"}
    assert summary["controller_spec"] == f"{plugin.resolve()}:Law"
    assert main(
        [
            "run",
            "--from",
            str(out / "summary.json"),
            "-q",
            "--no-plots",
            "-o",
            str(tmp_path / "again"),
        ]
    ) in (0, 1)
    assert (out / "log.csv").read_bytes() == (tmp_path / "again" / "log.csv").read_bytes()
