"""The test items of the plugin: one collector per level file, one item per level x seed.

A :class:`LevelFile` loads its level (with the ``--skidsteer-set`` overrides) when pytest
collects it, so a level that does not load is a collection error naming the file, the key
and what was expected. Each :class:`LevelItem` runs its level headless, writes the run's
folder and fails with the criteria that did not hold (and, against a baseline, with the
figures that got worse), naming the folder.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from sandbox.testing.baseline import baseline_entry, compare_figures, run_key
from sandbox.testing.messages import failed_criteria
from sandbox.testing.runs import (
    RunSpec,
    run_folder_name,
    run_once,
    shown_path,
    write_run,
)
from sandbox.testing.settings import IMPROVED, NO_BASELINE, RUN_DIR, SETTINGS
from sandbox.world.errors import LevelError, SandboxError
from sandbox.world.level import load_level


class LevelFailedError(Exception):
    """A level run did not pass: its criteria, the baseline, or an early stop."""


class LevelFile(pytest.File):
    """A level file: its items are the level x each seed."""

    def collect(self) -> Iterator[LevelItem]:
        """Load the level; yield one item per seed."""
        settings = self.config.stash[SETTINGS]
        source = shown_path(self.path)
        try:
            level = load_level(source, settings.overrides)
        except LevelError as exc:
            raise self.CollectError(f"bad level file {exc}") from None
        seeds: list[int | None] = [None] if settings.seeds is None else list(range(settings.seeds))
        for seed in seeds:
            spec = RunSpec(level, source, settings.controller, settings.backend, seed)
            name = level.name if seed is None else f"{level.name}[seed={seed}]"
            item = LevelItem.from_parent(self, name=name, spec=spec)
            item.add_marker("skidsteer")
            yield item


class LevelItem(pytest.Item):
    """One run of a level: passes when the level's criteria (and the baseline) hold."""

    def __init__(self, *, spec: RunSpec, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.spec = spec

    def runtest(self) -> None:
        """Run the level, write its folder, check the criteria and the baseline."""
        settings = self.config.stash[SETTINGS]
        spec = self.spec
        label = spec.label
        try:
            result = run_once(spec)
        except SandboxError as exc:  # the backend's check of the level, a bad parameter
            raise LevelFailedError(f"level {spec.level.name}: {exc}") from None
        worse_lines: list[str] = []
        if settings.baseline is not None:
            key = run_key(spec.level.name, label, spec.backend, int(result.summary["seed"]))
            recorded = settings.baseline.get(key)
            if recorded is None:
                self.user_properties.append((NO_BASELINE, key))
            else:
                new = baseline_entry(result.summary, label, result.passed, settings.overrides)
                worse, better = compare_figures(
                    recorded["figures"], new["figures"], settings.tolerance
                )
                worse_lines = [
                    f"worse than the baseline (tolerance {100 * settings.tolerance:g}%): "
                    + change.describe()
                    for change in worse
                ]
                for change in better:
                    self.user_properties.append((IMPROVED, f"{key}: {change.describe()}"))
        passed = result.passed and not worse_lines
        folder = self._folder(run_folder_name(spec), passed)
        draw = settings.plots == "all" or (settings.plots == "failed" and not passed)
        write_run(result, folder, "all" if draw else "none")
        self.user_properties.append((RUN_DIR, shown_path(folder)))
        if passed:
            return
        lines = [] if result.passed else failed_criteria(result.summary)
        lines += worse_lines
        head = (
            f"level {spec.level.name} (controller {result.summary['controller']}, "
            f"{spec.backend} backend, seed {result.summary['seed']}) failed:"
        )
        body = "\n".join(f"  {line}" for line in lines)
        raise LevelFailedError(f"{head}\n{body}\n  run folder: {shown_path(folder)}")

    def _folder(self, name: str, passed: bool) -> Path:
        """The run's folder: ``OUT/failed/NAME`` or ``OUT/passed/NAME``, else a tmp dir."""
        settings = self.config.stash[SETTINGS]
        if settings.out_dir is None:
            factory: pytest.TempPathFactory = getattr(self.config, "_tmp_path_factory")  # noqa: B009
            return factory.mktemp(name, numbered=True)
        for verdict in ("passed", "failed"):  # a folder left by an earlier session goes
            shutil.rmtree(settings.out_dir / verdict / name, ignore_errors=True)
        return settings.out_dir / ("passed" if passed else "failed") / name

    def repr_failure(
        self,
        excinfo: pytest.ExceptionInfo[BaseException],
        style: Any = None,
    ) -> str | Any:
        """A failed level as its message only; anything else as pytest shows it."""
        if isinstance(excinfo.value, LevelFailedError):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self) -> tuple[Path, int | None, str]:
        """Where the item comes from: the level file."""
        return self.path, None, f"level {self.name}"
