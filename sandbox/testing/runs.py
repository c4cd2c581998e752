"""One level run as the test plugin and ``skidsteer baseline save`` make it.

Both go through :func:`run_once`, so an item of the plugin and the baseline entry recorded
for it come from the same call with the same arguments: with the simulation deterministic,
the same level, controller, backend and seed give the same figures bit for bit.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from controllers.plugins import controller_label
from sandbox.sim.runner import RunResult, run_level, write_outputs
from sandbox.world.errors import LevelError
from sandbox.world.level import Level
from sandbox.world.shipped import resolve_level

PlotsWhen = Literal["failed", "all", "none"]
"""When a run's folder gets its plots: only failing runs (default), every run, or none."""


@dataclass(frozen=True, slots=True)
class RunSpec:
    """What a run is: the level (loaded, overrides applied), the controller, backend, seed.

    Attributes:
        level: the validated level.
        level_file: the file it came from (recorded in the summary).
        controller: a controller spec, or None for the level's own.
        backend: ``physics`` or ``kinematic``.
        seed: the seed, or None for the level's.
    """

    level: Level
    level_file: str
    controller: str | None
    backend: str
    seed: int | None

    @property
    def controller_spec(self) -> str:
        """The controller spec the run uses (the level's default when none was given)."""
        return self.controller or self.level.controller.name

    @property
    def label(self) -> str:
        """The controller's file-name-safe label (the class name of a ``module:Class``)."""
        return controller_label(self.controller_spec)

    @property
    def seed_used(self) -> int:
        """The seed the run uses [-]."""
        return self.level.seed if self.seed is None else self.seed


def run_once(spec: RunSpec) -> RunResult:
    """Run ``spec`` headless, writing nothing (:func:`write_run` writes its folder)."""
    return run_level(
        spec.level,
        controller=spec.controller_spec,
        backend=spec.backend,
        seed=spec.seed,
        plots=False,
        level_file=spec.level_file,
    )


def write_run(result: RunResult, out_dir: Path, plots: PlotsWhen = "failed") -> list[Path]:
    """Write a run's folder: log.csv, summary.json and, as ``plots`` says, the plots.

    Args:
        result: the runner's result.
        out_dir: the run's folder (made if missing).
        plots: which runs get ``trajectory.png`` and ``errors.png``.

    Returns:
        The files written; ``result.out_dir`` and ``result.files`` are set to match.
    """
    draw = plots == "all" or (plots == "failed" and not result.passed)
    result.out_dir = out_dir
    result.files = write_outputs(result, out_dir, plots=draw)
    return result.files


def run_folder_name(spec: RunSpec) -> str:
    """A run's folder name: level, controller label, backend and seed."""
    return f"{spec.level.name}-{spec.label}-{spec.backend}-seed{spec.seed_used}"


def shown_path(path: Path) -> str:
    """``path`` relative to the working directory where it can be (summaries, messages)."""
    try:
        return os.path.relpath(path)
    except ValueError:  # another drive
        return str(path)


def level_files(args: Sequence[str]) -> list[Path]:
    """The level files a list of arguments names: folders' ``*.toml``, files, shipped names.

    Raises:
        LevelError: an argument is neither a folder, a file nor a shipped level, or a
            folder holds no level file.
    """
    files: list[Path] = []
    for arg in args:
        path = Path(arg)
        if path.is_dir():
            found = sorted(path.glob("*.toml"))
            if not found:
                raise LevelError(arg, "", "no .toml level files in this folder")
            files += found
        else:
            files.append(resolve_level(arg))
    return [f.resolve() for f in files]
