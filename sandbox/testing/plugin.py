"""The pytest plugin: every level's pass criteria as a test, and the ``skidsteer_run`` fixture.

Installed with the package (entry point ``pytest11``), it stays off unless asked for::

    pytest --skidsteer-levels levels/ --skidsteer-controller my_pkg.laws:MyController

collects one item per level file x seed (``--skidsteer-seeds N``: seeds 0..N-1, else the
level's own), named after the level and marked ``skidsteer``. Without paths on the command
line the session holds the levels alone (pytest does not walk the current folder or
``testpaths``, so a checkout of this package inside the project is not collected); name
paths to run other tests beside them: ``pytest tests/ --skidsteer-levels levels/``.

Each item runs its level headless and fails with the criteria that did not hold and their
figures::

    level paper-circle-large-error (controller feedforward, physics backend, seed 0) failed:
      max position error after settle 232.6 cm > 5.0 cm
      run folder: runs/failed/paper-circle-large-error-feedforward-physics-seed0

The run's folder (``log.csv``, ``summary.json``, and plots when the run fails) goes under
pytest's temporary directory, or under ``--skidsteer-out DIR`` as ``DIR/failed/NAME`` or
``DIR/passed/NAME`` so that CI can upload the failing ones. With ``--skidsteer-baseline
DIR`` (recorded by ``skidsteer baseline save``) an item also fails when one of its error
figures got worse than the baseline by more than ``--skidsteer-tolerance`` (default 0:
exact, since runs are deterministic); improvements are listed at the end of the session
and recorded as JUnit properties. Items run in parallel under pytest-xdist (``-n 2``) with
the same results: each item is one independent, seeded run.

The fixture is available whether or not the plugin collects levels::

    def test_my_law_settles(skidsteer_run):
        result = skidsteer_run("paper-line", controller="my_pkg.laws:MyController",
                               backend="kinematic", overrides=["timing.duration_s=20"])
        assert result.summary["max_position_error_after_settle_m"] < 0.01
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

from sandbox.testing.settings import IMPROVED, NO_BASELINE, SETTINGS, Settings

if TYPE_CHECKING:
    from sandbox.testing.items import LevelFile

PLOTS_CHOICES = ("failed", "all", "none")


def pytest_addoption(parser: pytest.Parser) -> None:
    """The ``--skidsteer-*`` options."""
    group = parser.getgroup("skidsteer", "skidsteer level runs")
    group.addoption(
        "--skidsteer-levels",
        action="append",
        metavar="PATH",
        help="collect these levels as tests: a folder of .toml files, a level "
        "file or a shipped level's name (repeatable); the plugin is off without it",
    )
    group.addoption(
        "--skidsteer-controller",
        metavar="SPEC",
        help="controller: a registered name, package.module:Class or "
        "file.py:Class (default: each level's own)",
    )
    group.addoption(
        "--skidsteer-backend",
        default="physics",
        metavar="NAME",
        help="physics (default) or kinematic",
    )
    group.addoption(
        "--skidsteer-seeds",
        type=int,
        metavar="N",
        help="one item per seed 0..N-1 (default: each level's own seed)",
    )
    group.addoption(
        "--skidsteer-set",
        action="append",
        metavar="KEY=VALUE",
        default=[],
        help="override a field of every level, e.g. timing.duration_s=20",
    )
    group.addoption(
        "--skidsteer-out",
        metavar="DIR",
        help="write run folders to DIR/failed/ and DIR/passed/ "
        "(default: pytest's temporary directory)",
    )
    group.addoption(
        "--skidsteer-plots",
        choices=PLOTS_CHOICES,
        default="failed",
        help="which runs get plots: failed (default), all, none",
    )
    group.addoption(
        "--skidsteer-baseline",
        metavar="DIR",
        help="fail items whose error figures got worse than this baseline",
    )
    group.addoption(
        "--skidsteer-tolerance",
        default="0",
        metavar="TOL",
        help="how much worse than the baseline a figure may get: 10%% or 0.1 (default 0: exact)",
    )


def pytest_configure(config: pytest.Config) -> None:
    """Register the marker; with ``--skidsteer-levels``, check the options and switch on."""
    config.addinivalue_line("markers", "skidsteer: a level run collected by the skidsteer plugin")
    if not config.getoption("skidsteer_levels"):
        return
    from sandbox.world.errors import SandboxError

    try:
        settings = _settings(config)
    except SandboxError as exc:
        raise pytest.UsageError(f"skidsteer: {exc}") from None
    config.stash[SETTINGS] = settings
    if config.args_source != pytest.Config.ArgsSource.ARGS:
        config.args[:] = []  # no paths named: the levels alone, not testpaths or the folder
    known = {Path(arg).resolve() for arg in config.args}
    for path in sorted(settings.levels):
        if path not in known:
            config.args.append(str(path))
    config.pluginmanager.register(BaselineReport(), "skidsteer-baseline-report")


def _settings(config: pytest.Config) -> Settings:
    """The options, checked (every problem raises a ``SandboxError`` naming the option)."""
    from sandbox.backends import BACKENDS
    from sandbox.testing.baseline import load_baseline, parse_tolerance
    from sandbox.world.errors import SandboxError

    backend = config.getoption("skidsteer_backend")
    if backend not in BACKENDS:
        raise SandboxError(
            f"--skidsteer-backend {backend!r}: expected one of {', '.join(sorted(BACKENDS))}"
        )
    controller = config.getoption("skidsteer_controller")
    if controller:
        from controllers.plugins import resolve_controller

        resolve_controller(controller)  # a missing module or class fails before any run
    seeds = config.getoption("skidsteer_seeds")
    if seeds is not None and seeds < 1:
        raise SandboxError(f"--skidsteer-seeds {seeds}: expected a count >= 1")
    baseline_dir = config.getoption("skidsteer_baseline")
    out = config.getoption("skidsteer_out")
    from sandbox.testing.runs import level_files

    return Settings(
        levels=frozenset(level_files(config.getoption("skidsteer_levels"))),
        controller=controller or None,
        backend=backend,
        seeds=seeds,
        overrides=tuple(config.getoption("skidsteer_set")),
        out_dir=Path(out) if out else None,
        plots=config.getoption("skidsteer_plots"),
        baseline=load_baseline(Path(baseline_dir)) if baseline_dir else None,
        tolerance=parse_tolerance(config.getoption("skidsteer_tolerance")),
    )


def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> LevelFile | None:
    """A level file named by ``--skidsteer-levels`` (any other file is left alone)."""
    settings = parent.config.stash.get(SETTINGS, None)
    if settings is None or file_path.resolve() not in settings.levels:
        return None
    from sandbox.testing.items import LevelFile

    collector: LevelFile = LevelFile.from_parent(parent, path=file_path)
    return collector


class BaselineReport:
    """Gathers what the items said about the baseline and prints it at the end.

    It reads the reports' ``user_properties``, which pytest-xdist carries back from its
    workers, so the list is the same with or without ``-n``.
    """

    def __init__(self) -> None:
        self.improved: list[str] = []
        self.missing: list[str] = []

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        """Collect the baseline notes of each item's call phase."""
        if report.when != "call":
            return
        for name, value in report.user_properties:
            if name == IMPROVED:
                self.improved.append(str(value))
            elif name == NO_BASELINE:
                self.missing.append(str(value))

    def pytest_terminal_summary(self, terminalreporter: Any) -> None:
        """Print the improvements and the runs the baseline does not record."""
        if self.improved:
            terminalreporter.section("skidsteer: better than the baseline")
            for line in sorted(self.improved):
                terminalreporter.line(line)
        if self.missing:
            terminalreporter.section("skidsteer: not in the baseline")
            for line in sorted(self.missing):
                terminalreporter.line(line)


@pytest.fixture
def skidsteer_run(request: pytest.FixtureRequest, tmp_path: Path) -> Callable[..., Any]:
    """Run a level and return the runner's ``RunResult``, for tests with their own asserts.

    Call it as ``skidsteer_run(level, controller=None, *, overrides=(), **options)``:
    ``level`` is a level file, a shipped level's name, or a ``Level``; ``controller`` a
    spec (default: ``--skidsteer-controller``, else the level's own); ``overrides``
    ``KEY=VALUE`` items applied to a level read from a file; ``options`` go to
    ``sandbox.sim.runner.run_level`` (``backend`` defaults to ``--skidsteer-backend``).
    Each run's folder is written under the test's ``tmp_path``.
    """
    from sandbox.sim.runner import RunResult, run_level
    from sandbox.world.level import Level, load_level
    from sandbox.world.shipped import resolve_level

    counter: Iterator[int] = iter(range(1_000_000))

    def run(
        level: str | Path | Level,
        controller: str | None = None,
        *,
        overrides: Sequence[str] = (),
        **options: Any,
    ) -> RunResult:
        level_file: str | None = None
        if not isinstance(level, Level):
            level_file = str(resolve_level(str(level)))
            level = load_level(level_file, overrides)
        options.setdefault("backend", request.config.getoption("skidsteer_backend"))
        options.setdefault("out_dir", tmp_path / f"{level.name}-{next(counter)}")
        options.setdefault("level_file", level_file)
        spec = controller or request.config.getoption("skidsteer_controller")
        return run_level(level, controller=spec, **options)

    return run
