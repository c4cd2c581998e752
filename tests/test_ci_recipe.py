"""docs/ci.md: its workflows run the commands this test runs.

The test reads the GitHub Actions workflow and the GitLab CI job out of the page, checks
that they agree with each other (same command, report and artifact paths), and runs their
pytest command line verbatim in a folder laid out as the workflow assumes: the user's
package with its controller, the user's levels in ``levels/`` and a checkout of this
package in ``skidsteer/`` (holding two of the shipped levels, to keep the test short).
Then it checks that the report the publish step reads and the folders the upload step
takes are there. The baseline commands of the page run the same way.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
import yaml

from tests.conftest import LEVELS, ROOT

pytest_plugins = ["pytester"]

PAGE = ROOT / "docs" / "ci.md"


def blocks(language: str) -> list[str]:
    """The page's fenced code blocks in ``language``."""
    text = PAGE.read_text(encoding="utf-8")
    return re.findall(rf"^```{language}\n(.*?)^```", text, flags=re.S | re.M)


def github() -> dict[str, Any]:
    """The GitHub Actions workflow's only job."""
    workflow = yaml.safe_load(blocks("yaml")[0])
    (job,) = workflow["jobs"].values()
    return dict(job)


def gitlab() -> dict[str, Any]:
    """The GitLab CI job."""
    (job,) = yaml.safe_load(blocks("yaml")[1]).values()
    return dict(job)


def step(job: dict[str, Any], *, uses: str = "", runs: str = "") -> dict[str, Any]:
    """The one step of a GitHub job that uses an action, or whose command holds ``runs``."""
    found = [
        s
        for s in job["steps"]
        if (uses and s.get("uses", "").startswith(uses)) or (runs and runs in s.get("run", ""))
    ]
    assert len(found) == 1, (uses, runs, found)
    return dict(found[0])


def words(command: str) -> list[str]:
    return shlex.split(command)


def option(command: str, name: str) -> str:
    args = words(command)
    return args[args.index(name) + 1]


def test_both_jobs_run_the_same_commands_and_paths() -> None:
    gh, gl = github(), gitlab()
    command = step(gh, runs="python -m pytest")["run"]
    assert [words(c) for c in gl["script"]] == [words(command)]
    assert gl["variables"] == gh["env"]
    install = step(gh, runs="pip install")["run"]
    assert words(gl["before_script"][1]) == words(install)
    assert "pytest-xdist" in words(install) and "-n" in words(command)
    report = option(command, "--junitxml")
    assert step(gh, uses="mikepenz/action-junit-report")["with"]["report_paths"] == report
    assert gl["artifacts"]["reports"]["junit"] == report
    failed = f"{option(command, '--skidsteer-out')}/failed/"
    upload = step(gh, uses="actions/upload-artifact")
    assert upload["with"]["path"] == failed and gl["artifacts"]["paths"] == [failed]
    # both must still run when the levels failed (the job's pytest step exits 1)
    assert upload["if"] in ("failure()", "always()")
    assert step(gh, uses="mikepenz/action-junit-report")["if"] == "always()"
    assert gl["artifacts"]["when"] == "always"


def _checkouts(job: dict[str, Any]) -> list[dict[str, Any]]:
    return [s for s in job["steps"] if s.get("uses", "").startswith("actions/checkout")]


def test_install_and_levels_point_at_the_checkout() -> None:
    gh = github()
    path = _checkouts(gh)[1]["with"]["path"]
    install = words(step(gh, runs="pip install")["run"])
    assert f"./{path}" in install
    command = words(step(gh, runs="python -m pytest")["run"])
    levels = [command[i + 1] for i, a in enumerate(command) if a == "--skidsteer-levels"]
    assert levels == [f"{path}/levels", "levels"]
    assert gitlab()["before_script"][0].split()[-1] == path


def user_repository(root: Path, command: str) -> None:
    """Lay out what the workflow assumes: the user's package, levels, and the checkout."""
    module, cls = option(command, "--skidsteer-controller").split(":")
    package = root.joinpath(*module.split(".")).with_suffix(".py")
    package.parent.mkdir(parents=True)
    (package.parent / "__init__.py").write_text("")
    package.write_text(
        "from controllers.smc1 import Smc1\n\n\n"
        f'class {cls}(Smc1):\n    """The team\'s law: here the paper\'s SMC1."""\n'
    )
    shipped = root / "skidsteer" / "levels"
    shipped.mkdir(parents=True)
    for name in ("paper-line", "paper-circle-large-error"):
        shutil.copy(LEVELS / f"{name}.toml", shipped)
    # the user's own level: 30 cm off the line's start, judged from t = 0: it cannot pass
    own = (LEVELS / "paper-line.toml").read_text()
    own = own.replace('name = "paper-line"', 'name = "offset-line"')
    own = own.replace("x_m = 0.4", "x_m = 0.7").replace(
        "settle_after_s = 10.0", "settle_after_s = 0.0"
    )
    (root / "levels").mkdir()
    (root / "levels" / "offset-line.toml").write_text(own)


def run(command: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    """A command of the page, as CI runs it (``python``/``skidsteer``: this environment's)."""
    args = words(command)
    if args[0] == "python":
        args[0] = sys.executable
    elif args[0] == "skidsteer":
        args[:1] = [sys.executable, "-m", "sandbox"]
    environ = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_")}
    environ.update(env, PYTEST_DEBUG_TEMPROOT=str(cwd))
    return subprocess.run(args, cwd=cwd, env=environ, capture_output=True, text=True, check=False)


def test_workflow_command_runs_levels_reports_and_keeps_failing_runs(
    pytester: pytest.Pytester,
) -> None:
    gh = github()
    command = step(gh, runs="python -m pytest")["run"]
    user_repository(pytester.path, command)
    done = run(command, pytester.path, gh["env"])
    assert done.returncode == 1, done.stdout + done.stderr  # one level fails
    cases: dict[str, str] = {}
    report = pytester.path / option(command, "--junitxml")
    for case in ET.parse(report).getroot().iter("testcase"):
        failure = case.find("failure")
        cases[case.attrib["name"]] = "passed" if failure is None else failure.attrib["message"]
    assert cases.keys() == {"paper-line", "paper-circle-large-error", "offset-line"}
    assert cases["paper-line"] == cases["paper-circle-large-error"] == "passed"
    message = cases["offset-line"]
    match = re.search(r"max position error after settle (\d+\.\d) cm > 5\.0 cm", message)
    assert match and float(match.group(1)) >= 29.0, message  # ~30 cm at the first sample
    upload = pytester.path / step(gh, uses="actions/upload-artifact")["with"]["path"]
    (folder,) = upload.iterdir()
    assert folder.name == "offset-line-MyController-physics-seed0"
    assert f"run folder: {folder.relative_to(pytester.path)}" in message
    assert {p.name for p in folder.iterdir()} >= {
        "log.csv",
        "summary.json",
        "trajectory.png",
        "errors.png",
    }


def test_baseline_commands_record_what_the_workflow_runs(pytester: pytest.Pytester) -> None:
    gh = github()
    command = step(gh, runs="python -m pytest")["run"]
    save, extra = (b.strip() for b in blocks("sh")[1:3])
    assert save.startswith("skidsteer baseline save")
    user_repository(pytester.path, command)
    saved = run(save, pytester.path, gh["env"])
    assert saved.returncode == 0, saved.stderr
    assert "3 runs recorded" in saved.stdout
    done = run(f"{command} {extra}", pytester.path, gh["env"])
    assert done.returncode == 1  # offset-line still fails its criterion
    assert "worse than the baseline" not in done.stdout
    assert "not in the baseline" not in done.stdout  # every item is recorded: same runs
    assert "1 failed, 2 passed" in done.stdout
