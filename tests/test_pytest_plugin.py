"""The pytest plugin, run the standard way: inner pytest sessions through ``pytester``.

Most sessions run in-process on the kinematic backend with shortened levels (the point is
the plugin, not the physics); one passes shipped levels on the physics backend, and one
runs under pytest-xdist in a subprocess to show the same results as a single process.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest

from sandbox.cli.main import main
from sandbox.sim.runner import RunResult, run_level
from sandbox.world.level import load_level
from tests.conftest import LEVELS, shipped_level_paths

pytest_plugins = ["pytester"]

FAST = ["--skidsteer-backend", "kinematic", "--skidsteer-plots", "none"]

VOLATILE = {"wall_time_s", "physics_steps_per_s"}
"""Summary fields that measure the machine, not the run."""


def copy_levels(pytester: pytest.Pytester, *names: str) -> Path:
    """Copy shipped levels into the inner session's ``levels/`` folder."""
    folder = pytester.path / "levels"
    folder.mkdir(exist_ok=True)
    for name in names:
        shutil.copy(LEVELS / f"{name}.toml", folder)
    return folder


def junit_cases(path: Path) -> dict[str, str]:
    """A JUnit report's test cases: name -> "passed" or the failure message."""
    cases: dict[str, str] = {}
    for case in ET.parse(path).getroot().iter("testcase"):
        failure = case.find("failure")
        cases[case.attrib["name"]] = "passed" if failure is None else failure.attrib["message"]
    return cases


def test_off_without_its_option(pytester: pytest.Pytester) -> None:
    copy_levels(pytester, "paper-line")
    pytester.makepyfile(test_plain="def test_plain():\n    pass\n")
    result = pytester.runpytest("-p", "no:cacheprovider", "--co", "-q")
    result.stdout.fnmatch_lines(["test_plain.py::test_plain", "1 test collected*"])
    result.stdout.no_fnmatch_line("*paper-line*")


def test_collects_every_shipped_level_once_per_seed(pytester: pytest.Pytester) -> None:
    names = sorted(tomllib.loads(p.read_text())["name"] for p in shipped_level_paths())
    # an ini file of its own: the levels' folder lies in this repository, whose
    # pyproject.toml would otherwise configure the inner session (coverage and all)
    ini = ["-c", str(pytester.makeini("[pytest]\n"))]
    result = pytester.inline_run(*ini, "--co", "--skidsteer-levels", str(LEVELS))
    items = [rep.item.name for rep in result.getcalls("pytest_itemcollected")]
    assert sorted(items) == names
    seeded = pytester.inline_run(
        *ini, "--co", "--skidsteer-levels", str(LEVELS), "--skidsteer-seeds", "2"
    )
    items = sorted(rep.item.name for rep in seeded.getcalls("pytest_itemcollected"))
    assert items == sorted(f"{n}[seed={s}]" for n in names for s in (0, 1))


def test_shipped_levels_pass_with_their_controller_on_physics(pytester: pytest.Pytester) -> None:
    """smc1 is the controller the shipped levels are set for (``[controller] name``)."""
    copy_levels(pytester, "paper-line", "paper-circle")
    result = pytester.runpytest(
        "--skidsteer-levels",
        "levels",
        "--skidsteer-controller",
        "smc1",
        "--skidsteer-out",
        "runs",
        "-p",
        "no:cacheprovider",
    )
    result.assert_outcomes(passed=2)
    for name in ("paper-line", "paper-circle"):
        folder = pytester.path / "runs" / "passed" / f"{name}-smc1-physics-seed0"
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["passed"] and summary["backend"] == "physics"
        assert (folder / "log.csv").is_file()
        assert not (folder / "trajectory.png").exists()  # plots only for failing runs
    assert not (pytester.path / "runs" / "failed").exists()


def test_failing_level_names_the_criterion_figures_and_folder(pytester: pytest.Pytester) -> None:
    """Feedforward has no feedback: it cannot remove the level's 55 cm start error."""
    copy_levels(pytester, "paper-circle-large-error")
    result = pytester.runpytest(
        "--skidsteer-levels",
        "levels",
        "--skidsteer-controller",
        "feedforward",
        "--skidsteer-backend",
        "kinematic",
        "--skidsteer-set",
        "timing.duration_s=30",
        "--skidsteer-out",
        "runs",
        "-p",
        "no:cacheprovider",
    )
    result.assert_outcomes(failed=1)
    out = result.stdout.str()
    assert "Traceback" not in out and "raise " not in out
    match = re.search(r"max position error after settle (\d+\.\d+) cm > 5\.0 cm", out)
    assert match, out
    name = "paper-circle-large-error-feedforward-kinematic-seed0"
    assert f"run folder: runs/failed/{name}" in out
    folder = pytester.path / "runs" / "failed" / name
    summary = json.loads((folder / "summary.json").read_text())
    assert not summary["passed"]
    limit = load_level(LEVELS / "paper-circle-large-error.toml").criteria
    assert limit.max_position_error_after_settle_m == 0.05  # the "5.0 cm" of the message
    figure = summary["max_position_error_after_settle_m"]
    assert float(match.group(1)) == round(100 * figure, 1)
    assert figure > 0.05
    for file in ("log.csv", "trajectory.png", "errors.png"):
        assert (folder / file).is_file(), file


def test_bad_level_file_is_a_collection_error_naming_it(pytester: pytest.Pytester) -> None:
    folder = copy_levels(pytester, "paper-line")
    raw = (LEVELS / "paper-line.toml").read_text().replace("speed_mps", "speedy_mps")
    (folder / "typo.toml").write_text(raw)
    (folder / "broken.toml").write_text("name = 'x'\n[start\n")
    result = pytester.runpytest("--skidsteer-levels", "levels", "-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.INTERRUPTED
    result.stdout.fnmatch_lines(
        [
            "*ERROR collecting levels/broken.toml*",
            "bad level file levels/broken.toml: invalid TOML: *",
            "*ERROR collecting levels/typo.toml*",
            "bad level file levels/typo.toml: trajectory.speedy_mps: *",
        ]
    )
    assert "Traceback" not in result.stdout.str()


def test_bad_override_is_a_collection_error_naming_file_and_key(
    pytester: pytest.Pytester,
) -> None:
    copy_levels(pytester, "paper-line")
    result = pytester.runpytest(
        "--skidsteer-levels",
        "levels",
        "--skidsteer-set",
        "timing.duration_s=-1",
        "-p",
        "no:cacheprovider",
    )
    result.stdout.fnmatch_lines(["bad level file levels/paper-line.toml: timing.duration_s: *"])


@pytest.mark.parametrize(
    ("option", "value", "words"),
    [
        ("--skidsteer-controller", "nope", "unknown controller 'nope'"),
        ("--skidsteer-backend", "warp", "--skidsteer-backend 'warp': expected one of"),
        ("--skidsteer-tolerance", "ten", "--skidsteer-tolerance 'ten': expected a percentage"),
        ("--skidsteer-baseline", "missing", "missing/baseline.json: no baseline here"),
        ("--skidsteer-seeds", "0", "--skidsteer-seeds 0: expected a count >= 1"),
    ],
)
def test_bad_option_is_a_usage_error(
    pytester: pytest.Pytester, option: str, value: str, words: str
) -> None:
    copy_levels(pytester, "paper-line")
    result = pytester.runpytest("--skidsteer-levels", "levels", option, value)
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    assert words in result.stderr.str()


def test_missing_level_argument_is_a_usage_error(pytester: pytest.Pytester) -> None:
    result = pytester.runpytest("--skidsteer-levels", "no-such-level")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    assert "no-such-level: no such level file or shipped level" in result.stderr.str()


def test_names_paths_run_beside_the_levels(pytester: pytest.Pytester) -> None:
    copy_levels(pytester, "paper-line")
    pytester.makepyfile(test_plain="def test_plain():\n    pass\n")
    alone = pytester.runpytest("--co", "-q", "--skidsteer-levels", "levels")
    alone.stdout.fnmatch_lines(["levels/paper-line.toml::paper-line", "1 test collected*"])
    both = pytester.runpytest("--co", "-q", "test_plain.py", "--skidsteer-levels", "levels")
    both.stdout.fnmatch_lines(["*2 tests collected*"])


def _xdist_session(pytester: pytest.Pytester, out: str, *extra: str) -> pytest.RunResult:
    args = [
        "--skidsteer-levels",
        "levels",
        "--skidsteer-seeds",
        "2",
        *FAST,
        "--skidsteer-set",
        "timing.duration_s=15",
        "--skidsteer-set",
        "criteria.max_position_error_after_settle_m=0.01",
        "--skidsteer-out",
        out,
        "--junitxml",
        f"{out}.xml",
        "-p",
        "no:cacheprovider",
        *extra,
    ]
    return pytester.runpytest_subprocess(*args) if "-n" in extra else pytester.runpytest(*args)


def test_xdist_gives_the_same_results_as_one_process(pytester: pytest.Pytester) -> None:
    copy_levels(pytester, "paper-line", "paper-circle")
    # a baseline whose paper-circle seed-1 figure is twice the run's: reported as better
    assert (
        main(
            [
                "baseline",
                "save",
                "base",
                "levels",
                "--seeds",
                "2",
                "--backend",
                "kinematic",
                "--set",
                "timing.duration_s=15",
                "-q",
            ]
        )
        == 0
    )
    data = json.loads((pytester.path / "base" / "baseline.json").read_text())
    figures = data["runs"]["paper-circle|smc1|kinematic|1"]["figures"]
    figures["rms_position_error_m"] *= 2
    (pytester.path / "base" / "baseline.json").write_text(json.dumps(data))
    single = _xdist_session(pytester, "one", "--skidsteer-baseline", "base")
    parallel = _xdist_session(pytester, "two", "--skidsteer-baseline", "base", "-n", "2")
    parallel.stdout.fnmatch_lines(["*2 workers*"])
    for session in (single, parallel):
        session.stdout.fnmatch_lines(
            [
                "*skidsteer: better than the baseline*",
                "paper-circle|smc1|kinematic|1: rms position error * (-50.0%)",
            ]
        )
    outcomes = single.parseoutcomes()
    assert parallel.parseoutcomes() == outcomes
    assert outcomes["passed"] >= 1 and outcomes["failed"] >= 1  # both kinds compared
    one = junit_cases(pytester.path / "one.xml")
    two = junit_cases(pytester.path / "two.xml")
    assert one.keys() == two.keys() and len(one) == 4
    for name, verdict in one.items():
        assert verdict.replace("one/", "two/") == two[name]
    runs = sorted(
        p.relative_to(pytester.path / "one")
        for p in (pytester.path / "one").glob("*/*/summary.json")
    )
    assert len(runs) == 4
    for rel in runs:
        a = json.loads((pytester.path / "one" / rel).read_text())
        b = json.loads((pytester.path / "two" / rel).read_text())
        assert {k: v for k, v in a.items() if k not in VOLATILE} == {
            k: v for k, v in b.items() if k not in VOLATILE
        }
        log = rel.parent / "log.csv"
        assert (pytester.path / "one" / log).read_bytes() == (
            pytester.path / "two" / log
        ).read_bytes()


def test_run_folder_is_a_junit_property(pytester: pytest.Pytester) -> None:
    copy_levels(pytester, "paper-line")
    pytester.runpytest(
        "--skidsteer-levels",
        "levels",
        *FAST,
        "--skidsteer-set",
        "timing.duration_s=12",
        "--junitxml",
        "report.xml",
    )
    root = ET.parse(pytester.path / "report.xml").getroot()
    props = {p.attrib["name"]: p.attrib["value"] for p in root.iter("property")}
    assert Path(props["skidsteer_run_dir"], "summary.json").is_file()


def test_fixture_returns_the_runners_result(skidsteer_run: Any, tmp_path: Path) -> None:
    result = skidsteer_run(
        "paper-line", controller="smc1", backend="kinematic", overrides=["timing.duration_s=12"]
    )
    assert isinstance(result, RunResult)
    assert result.out_dir is not None and result.out_dir.parent == tmp_path
    written = json.loads((result.out_dir / "summary.json").read_text())
    assert written == json.loads(json.dumps(result.summary))
    level = load_level(LEVELS / "paper-line.toml", ["timing.duration_s=12"])
    direct = run_level(level, controller="smc1", backend="kinematic", plots=False)
    assert direct.sim.log.array().tobytes() == result.sim.log.array().tobytes()


def test_fixture_defaults_come_from_the_plugin_options(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(
        test_uses_fixture="""
        def test_it(skidsteer_run):
            result = skidsteer_run("paper-line", overrides=["timing.duration_s=3"], plots=False)
            assert result.summary["backend"] == "kinematic"
            assert result.summary["controller"] == "feedforward"
    """
    )
    result = pytester.runpytest(
        "--skidsteer-backend", "kinematic", "--skidsteer-controller", "feedforward"
    )
    result.assert_outcomes(passed=1)


def test_loading_the_plugin_leaves_the_simulation_unimported() -> None:
    """pytest loads the plugin in every session of the environment: it must stay light."""
    code = (
        "import sys, sandbox.testing.plugin; "
        "print(sorted(m for m in sys.modules if m.startswith(('sandbox.sim', 'numpy', "
        "'pymunk', 'controllers'))))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_a_run_that_stops_early_says_why(pytester: pytest.Pytester) -> None:
    """A controller that raises at t = 1 s: no samples after the 10 s settle time exist."""
    copy_levels(pytester, "paper-line")
    pytester.makepyfile(
        boom="""
        class Boom:
            def reset(self, spec, rng):
                pass

            def control(self, obs):
                if obs.t >= 1.0:
                    raise RuntimeError("lost")
                from sandbox.world.types import TwistCommand
                return TwistCommand(0.0, 0.0, 0.0)
        """
    )
    result = pytester.runpytest(
        "--skidsteer-levels", "levels", "--skidsteer-controller", "boom.py:Boom", *FAST
    )
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(
        [
            "  the run stopped early: controller 'boom.py:Boom' raised at t = 1.000 s: "
            "RuntimeError('lost')",
            "  max position error after settle: no value (no samples to measure it on), limit 5 cm",
        ]
    )


def test_a_run_that_cannot_start_fails_in_one_line(pytester: pytest.Pytester) -> None:
    """An unknown controller parameter in the level loads, but the run cannot be built."""
    copy_levels(pytester, "paper-line")
    result = pytester.runpytest(
        "--skidsteer-levels", "levels", *FAST,
        "--skidsteer-set", "controller.tuning.smc1.no_such_gain=1",
    )  # fmt: skip
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["level paper-line: *no_such_gain*"])
    assert "Traceback" not in result.stdout.str()
