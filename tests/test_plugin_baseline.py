"""Regression baselines: ``skidsteer baseline save`` and the plugin's ``--skidsteer-baseline``."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

import sandbox.sim.runner  # noqa: F401  (the stack loaded before pytester's in-process runs)
from sandbox.cli.main import main
from sandbox.testing.baseline import (
    BaselineError,
    compare_figures,
    load_baseline,
    parse_tolerance,
    run_key,
)
from tests.conftest import LEVELS

pytest_plugins = ["pytester"]

RUN = ["--backend", "kinematic", "--set", "timing.duration_s=15"]
"""The runs: the kinematic backend, levels cut to 15 s (past their 10 s settle time)."""

SESSION = [
    "--skidsteer-levels",
    "levels",
    "--skidsteer-backend",
    "kinematic",
    "--skidsteer-set",
    "timing.duration_s=15",
    "--skidsteer-plots",
    "none",
    "-p",
    "no:cacheprovider",
]
"""The pytest options that make the same runs as ``RUN``."""

CIRCLE = run_key("paper-circle", "smc1", "kinematic", 0)


@pytest.fixture
def recorded(pytester: pytest.Pytester, capsys: pytest.CaptureFixture[str]) -> Path:
    """A baseline of paper-circle and paper-line, saved through the command line."""
    (pytester.path / "levels").mkdir()
    for name in ("paper-circle", "paper-line"):
        shutil.copy(LEVELS / f"{name}.toml", pytester.path / "levels")
    assert main(["baseline", "save", "base", "levels", *RUN]) == 0
    out = capsys.readouterr().out
    assert "2 runs recorded -> base/baseline.json" in out
    return pytester.path / "base"


def _edit(folder: Path, key: str, figure: str, factor: float) -> float:
    """Scale one recorded figure; return the run's actual value."""
    path = folder / "baseline.json"
    data = json.loads(path.read_text())
    actual = float(data["runs"][key]["figures"][figure])
    data["runs"][key]["figures"][figure] = actual * factor
    path.write_text(json.dumps(data))
    return actual


def test_save_records_the_runs_figures(recorded: Path) -> None:
    runs = load_baseline(recorded)
    assert sorted(runs) == [CIRCLE, run_key("paper-line", "smc1", "kinematic", 0)]
    entry = runs[CIRCLE]
    assert entry["set"] == ["timing.duration_s=15"]
    assert entry["level_file"] == "levels/paper-circle.toml"
    assert all(isinstance(v, float) and v >= 0 for v in entry["figures"].values())


def test_same_runs_match_the_baseline_exactly(pytester: pytest.Pytester, recorded: Path) -> None:
    """Deterministic runs: tolerance 0 holds for the very runs the baseline recorded."""
    result = pytester.runpytest(*SESSION, "--skidsteer-baseline", "base")
    result.assert_outcomes(passed=2)
    out = result.stdout.str()
    assert "better than the baseline" not in out and "not in the baseline" not in out


def test_worse_than_tolerance_fails_within_passes(
    pytester: pytest.Pytester, recorded: Path
) -> None:
    # the recorded figure is the actual one / 1.05: the run is 5 % worse than its baseline
    _edit(recorded, CIRCLE, "rms_position_error_m", 1 / 1.05)
    loose = pytester.runpytest(
        *SESSION, "--skidsteer-baseline", "base", "--skidsteer-tolerance", "10%"
    )
    loose.assert_outcomes(passed=2)
    tight = pytester.runpytest(
        *SESSION, "--skidsteer-baseline", "base", "--skidsteer-tolerance", "1%"
    )
    tight.assert_outcomes(passed=1, failed=1)
    out = tight.stdout.str()
    assert re.search(
        r"worse than the baseline \(tolerance 1%\): rms position error "
        r"[\d.]+ cm, baseline [\d.]+ cm \(\+5\.0%\)",
        out,
    ), out
    assert "run folder: " in out


def test_improvements_are_reported_and_missing_runs_listed(
    pytester: pytest.Pytester, recorded: Path
) -> None:
    # recorded 1.5 times the actual figure: the run is a third better than its baseline
    _edit(recorded, CIRCLE, "max_position_error_after_settle_m", 1.5)
    shutil.copy(LEVELS / "paper-line-stones.toml", pytester.path / "levels")
    result = pytester.runpytest(*SESSION, "--skidsteer-baseline", "base")
    result.assert_outcomes(passed=3)
    result.stdout.fnmatch_lines(
        [
            "*skidsteer: better than the baseline*",
            f"{CIRCLE}: max position error after settle * cm, baseline * cm (-33.3%)",
            "*skidsteer: not in the baseline*",
            "paper-line-stones|smc1|kinematic|0",
        ]
    )


def test_save_again_replaces_its_runs_and_keeps_others(
    pytester: pytest.Pytester, recorded: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    actual = _edit(recorded, CIRCLE, "rms_position_error_m", 2.0)
    assert main(["baseline", "save", "base", "levels/paper-circle.toml", *RUN, "-q"]) == 0
    runs = load_baseline(recorded)
    assert runs[CIRCLE]["figures"]["rms_position_error_m"] == actual
    assert len(runs) == 2


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["nowhere-level"], "nowhere-level: no such level file or shipped level"),
        (["paper-line", "--controller", "nope"], "unknown controller 'nope'"),
        (["paper-line", "--seeds", "0"], "--seeds 0: expected a count >= 1"),
        (["paper-line", "--set", "timing.duration_s=-1"], "timing.duration_s"),
    ],
)
def test_save_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], words: str
) -> None:
    assert main(["baseline", "save", str(tmp_path / "b"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1
    assert not (tmp_path / "b").exists()


def test_invalid_baseline_file_names_it(tmp_path: Path) -> None:
    (tmp_path / "baseline.json").write_text('{"format": 7, "runs": {}}')
    with pytest.raises(BaselineError, match=r"baseline\.json: format: expected 1"):
        load_baseline(tmp_path)


@pytest.mark.parametrize("text", ["-5%", "ten", "nan", ""])
def test_bad_tolerance(text: str) -> None:
    with pytest.raises(BaselineError, match="--skidsteer-tolerance"):
        parse_tolerance(text)


def test_a_figure_lost_is_worse_and_an_unrecorded_one_is_not_compared() -> None:
    old = {"rms_position_error_m": 0.02, "max_position_error_after_settle_m": None}
    new = {"rms_position_error_m": None, "max_position_error_after_settle_m": 0.5}
    worse, better = compare_figures(old, new, 0.5)
    assert [c.key for c in worse] == ["rms_position_error_m"] and better == []
    assert worse[0].describe() == "rms position error: no value, baseline 2 cm"


def test_save_has_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["baseline", "save", "--help"]) == 0  # main() returns argparse's exit code
    assert "usage: skidsteer baseline save" in capsys.readouterr().out
