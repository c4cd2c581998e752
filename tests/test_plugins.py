"""Custom controllers: file, module and entry-point specs, and the faults users meet."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from controllers import make_controller
from controllers.plugins import (
    ENTRY_POINT_GROUP,
    PluginError,
    controller_label,
    describe_plugins,
    portable_spec,
    resolve_controller,
)
from sandbox.cli.main import main
from sandbox.outputs.compare import compare
from sandbox.sim.runner import EXIT_ABORTED, run_level
from sandbox.world.errors import ParameterError, SandboxError, UnknownNameError
from sandbox.world.level import load_level, validate_level
from tests.conftest import BASE_LEVEL, LEVELS, ROOT

EXAMPLE = "examples/my_controller.py:MyController"

GOOD = '''
import math
from pydantic import Field
from controllers.base import Params
from sandbox.world.types import TwistCommand, WheelSpeeds


class Straight:
    """Drives straight at a fixed wheel speed."""

    class Params(Params):
        wheel_radps: float = Field(4.0, ge=0)

    def __init__(self, params=None):
        self.params = params or Straight.Params()

    def reset(self, spec, rng):
        pass

    def control(self, obs):
        return WheelSpeeds(self.params.wheel_radps, self.params.wheel_radps)


class NoParams:
    def reset(self, spec, rng):
        pass

    def control(self, obs):
        return TwistCommand(obs.reference.u_d, 0.0, obs.reference.r_d)


class Raises(NoParams):
    def control(self, obs):
        if obs.t >= 0.5:
            raise RuntimeError("sensor fusion diverged")
        return super().control(obs)


class ReturnsNan(NoParams):
    def control(self, obs):
        return WheelSpeeds(math.nan if obs.t >= 0.5 else 1.0, 1.0)


class ReturnsTuple(NoParams):
    def control(self, obs):
        return (1.0, 1.0)


class NoControl:
    def reset(self, spec, rng):
        pass


class BadSignature(NoParams):
    def control(self):
        return None


class BadParams(NoParams):
    Params = dict


class RequiredParam(NoParams):
    class Params(Params):
        gain: float


class BrokenInit(NoParams):
    def __init__(self):
        raise ValueError("no calibration file")


not_a_class = 3
'''


@pytest.fixture
def plugin_file(tmp_path: Path) -> Path:
    path = tmp_path / "laws.py"
    path.write_text(GOOD, encoding="utf-8")
    return path


def spec(path: Path, cls: str) -> str:
    return f"{path}:{cls}"


def short_level(duration_s: float = 2.0) -> object:
    raw = dict(BASE_LEVEL, timing={"duration_s": duration_s})
    return validate_level(raw)


# ----------------------------------------------------------------------------- loading


def test_file_spec_builds_and_runs(plugin_file: Path) -> None:
    ctrl = make_controller(spec(plugin_file, "Straight"), {"wheel_radps": 2.0})
    assert type(ctrl).__name__ == "Straight"
    assert ctrl.params.wheel_radps == 2.0  # type: ignore[attr-defined]
    result = run_level(
        short_level(),
        controller=spec(plugin_file, "Straight"),  # type: ignore[arg-type]
        backend="kinematic",
        plots=False,
    )
    assert result.summary["error"] is None
    assert result.summary["controller"] == spec(plugin_file, "Straight")
    assert result.summary["controller_params"] == {"wheel_radps": 4.0}


def test_same_file_is_imported_once(plugin_file: Path) -> None:
    a = resolve_controller(spec(plugin_file, "Straight"))
    b = resolve_controller(spec(plugin_file, "NoParams"))
    assert a.__module__ == b.__module__
    assert resolve_controller(spec(plugin_file, "Straight")) is a


def test_module_spec(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pkg = tmp_path / "mypkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "laws.py").write_text(GOOD)
    monkeypatch.syspath_prepend(str(tmp_path))
    ctrl = make_controller("mypkg.laws:NoParams")
    assert type(ctrl).__name__ == "NoParams"


def _fake_distribution(root: Path, entry_points: str) -> None:
    dist = root / "skidsteer_fake_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: skidsteer-fake-plugin\nVersion: 1.0\n"
    )
    (dist / "entry_points.txt").write_text(entry_points)


def test_entry_point_spec(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "fake_laws.py").write_text(GOOD)
    _fake_distribution(
        tmp_path,
        f"[{ENTRY_POINT_GROUP}]\nstraight = fake_laws:Straight\n"
        "broken = fake_laws:Missing\nfeedforward = fake_laws:NoParams\n",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert type(make_controller("straight")).__name__ == "Straight"
    # a built-in name wins over an entry point that shadows it
    assert type(make_controller("feedforward")).__name__ == "Feedforward"
    assert describe_plugins() == {"broken": "fake_laws:Missing", "straight": "fake_laws:Straight"}
    with pytest.raises(
        PluginError,
        match=r"controller 'broken': loading entry point "
        r"'fake_laws:Missing' failed: AttributeError",
    ):
        make_controller("broken")
    with pytest.raises(UnknownNameError, match="did you mean 'straight'"):
        make_controller("straigt")


def test_entry_point_through_the_cli(tmp_path: Path) -> None:
    (tmp_path / "fake_laws.py").write_text(GOOD)
    _fake_distribution(tmp_path, f"[{ENTRY_POINT_GROUP}]\nstraight = fake_laws:Straight\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path), MPLBACKEND="Agg")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sandbox",
            "run",
            "paper-line",
            "-c",
            "straight",
            "-q",
            "--no-plots",
            "--backend",
            "kinematic",
            "--duration",
            "2",
            "-p",
            "wheel_radps=3",
            "--out",
            str(tmp_path / "out"),
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode in (0, 1), proc.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["controller"] == "straight"
    assert summary["controller_params"] == {"wheel_radps": 3.0}


def test_example_controller_runs_from_the_cli(tmp_path: Path) -> None:
    """The README's example: skidsteer run levels/paper-circle.toml --controller FILE:CLASS."""
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sandbox",
            "run",
            "levels/paper-circle.toml",
            "--controller",
            EXAMPLE,
            "--out",
            str(tmp_path),
            "--no-plots",
            "--duration",
            "20",
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["controller"] == EXAMPLE
    assert summary["passed"] is True
    assert summary["max_position_error_after_settle_m"] < 0.01
    assert set(summary["controller_params"]) == {"lookahead_s", "k_speed", "turn_rate"}


def test_example_controller_recovers_from_a_large_error() -> None:
    level = load_level(LEVELS / "paper-circle-large-error.toml")
    result = run_level(level, controller=str(ROOT / EXAMPLE), backend="physics", plots=False)
    assert result.passed, result.summary


def test_compare_accepts_a_file_spec(plugin_file: Path) -> None:
    runs = compare(
        [(short_level(), "<test>")],
        ["feedforward", spec(plugin_file, "NoParams")],  # type: ignore[list-item]
        backend="kinematic",
        progress=False,
    )
    assert [r.controller for r in runs] == ["feedforward", spec(plugin_file, "NoParams")]
    assert all(r.summary["error"] is None for r in runs)


def test_helpers() -> None:
    assert controller_label("a/b/c.py:My Law") == "My_Law"
    assert portable_spec("examples/x.py:C").endswith("/examples/x.py:C")
    assert Path(portable_spec("examples/x.py:C").rpartition(":")[0]).is_absolute()
    assert portable_spec("pkg.mod:C") == "pkg.mod:C"


# ------------------------------------------------------------------------ load faults


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (
            "Straigth",
            r"no class 'Straigth' in '.*laws\.py'; did you mean 'Straight'\? "
            r"\(classes defined there: .*NoParams",
        ),
        ("not_a_class", r"'not_a_class' is a int, not a class"),
        ("NoControl", r"class NoControl has no control\(obs\) method"),
        (
            "BadSignature",
            r"BadSignature\.control must accept \(obs\), but its signature is "
            r"control\(self\)",
        ),
        ("BadParams", r"BadParams\.Params must be a pydantic model"),
        ("RequiredParam", r"Params field\(s\) 'gain' have no default"),
        ("BrokenInit", r"constructing BrokenInit failed: ValueError: no calibration file"),
    ],
)
def test_bad_class_is_a_one_line_plugin_error(plugin_file: Path, cls: str, message: str) -> None:
    name = spec(plugin_file, cls)
    with pytest.raises(PluginError, match=message) as info:
        make_controller(name)
    text = str(info.value)
    assert text.startswith(f"controller {name!r}: ")
    assert "\n" not in text


def test_bad_parameter_names_the_spec(plugin_file: Path) -> None:
    name = spec(plugin_file, "Straight")
    with pytest.raises(ParameterError, match=rf"controller {name!r}: parameter 'gain': unknown"):
        make_controller(name, {"gain": 1.0})
    with pytest.raises(ParameterError, match="takes no parameters"):
        make_controller(spec(plugin_file, "NoParams"), {"gain": 1.0})


def test_missing_file_module_and_syntax_errors(tmp_path: Path) -> None:
    with pytest.raises(PluginError, match=r"no such file: '.*nope\.py'"):
        make_controller(f"{tmp_path}/nope.py:X")
    with pytest.raises(PluginError, match="is a folder, not a file"):
        make_controller(f"{tmp_path}/:X")
    with pytest.raises(PluginError, match=r"name the class too, as .*x\.py:ClassName"):
        make_controller(f"{tmp_path}/x.py")
    with pytest.raises(PluginError, match=r"no module named 'no_such_package_xyz'"):
        make_controller("no_such_package_xyz.laws:X")
    bad = tmp_path / "bad.py"
    bad.write_text("def control(:\n")
    with pytest.raises(PluginError, match=r"importing '.*bad\.py' failed: SyntaxError: .*line 1"):
        make_controller(f"{bad}:X")
    raising = tmp_path / "raising.py"
    raising.write_text("import no_such_dependency_xyz\n")
    with pytest.raises(
        PluginError,
        match=r"failed: ModuleNotFoundError: No module named "
        r"'no_such_dependency_xyz'",
    ):
        make_controller(f"{raising}:X")
    assert not [m for m in sys.modules if "raising" in m and m.startswith("skidsteer_plugin_")]


def test_module_spec_hints_at_a_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "loose.py").write_text(GOOD)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(
        PluginError,
        match=r"no module named 'loose'; did you mean "
        r"loose\.py:Straight\?",
    ):
        resolve_controller("loose:Straight")


def test_cli_load_faults_are_one_line_exit_2(plugin_file: Path, tmp_path: Path) -> None:
    for name, expected in [
        (spec(plugin_file, "Straigth"), "did you mean 'Straight'"),
        (f"{tmp_path}/missing.py:X", "no such file"),
        ("feedfoward", "did you mean 'feedforward'"),
    ]:
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "sandbox",
                "run",
                "paper-line",
                "-c",
                name,
                "-q",
                "--out",
                str(tmp_path / "o"),
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], proc.stderr
        assert "Traceback" not in proc.stderr


def test_is_a_sandbox_error() -> None:
    assert issubclass(PluginError, SandboxError)


# ------------------------------------------------------------------------- run faults


@pytest.mark.parametrize(
    ("cls", "problem"),
    [
        ("Raises", "raised at t = 0.500 s: RuntimeError('sensor fusion diverged')"),
        ("ReturnsNan", "at t = 0.500 s: non-finite or non-numeric value in WheelSpeeds"),
        ("ReturnsTuple", "at t = 0.000 s: expected a TwistCommand or WheelSpeeds, got tuple"),
    ],
)
def test_run_faults_name_controller_time_and_problem(
    plugin_file: Path, cls: str, problem: str, tmp_path: Path
) -> None:
    name = spec(plugin_file, cls)
    code = main(
        [
            "run",
            "paper-line",
            "-c",
            name,
            "-q",
            "--no-plots",
            "--backend",
            "kinematic",
            "--duration",
            "2",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == EXIT_ABORTED
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["error"] == f"controller {name!r} {problem}" or (
        summary["error"].startswith(f"controller {name!r} ") and problem in summary["error"]
    )
    assert (tmp_path / "log.csv").is_file()


def test_example_file_is_documented() -> None:
    text = textwrap.dedent((ROOT / "examples" / "my_controller.py").read_text())
    assert "skidsteer run levels/paper-circle.toml --controller " + EXAMPLE in text
