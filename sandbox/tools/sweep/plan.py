"""What a sweep runs: parameter grids, the sweep's configuration and its jobs.

:func:`plan_jobs` checks a :class:`SweepConfig` and lists one :class:`SweepJob` per run
(grid point x seed) before anything runs; :func:`make_tasks` groups the jobs for the
workers (``sandbox.tools.sweep.execute``).
"""

from __future__ import annotations

import copy
import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandbox.tools.sweep.randomize import check_randomize, randomized_level
from sandbox.world.errors import SweepError

if TYPE_CHECKING:  # numpy and the level schema load only when a sweep runs (CLI start-up)
    from sandbox.world.level import Level


# ------------------------------------------------------------------------------- grids


def split_values(text: str) -> list[str]:
    """Split a grid's values at commas outside brackets and quotes.

    >>> split_values("0.6, 0.8,[1, 2],'a,b'")
    ['0.6', '0.8', '[1, 2]', "'a,b'"]
    """
    values: list[str] = []
    depth, quote, current = 0, "", ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            values.append(current.strip())
            current = ""
            continue
        current += ch
    values.append(current.strip())
    return [v for v in values if v]


def parse_grid(items: Sequence[str]) -> dict[str, list[str]]:
    """``--grid KEY=v1,v2,...`` arguments as key to value texts (TOML, as ``--set``).

    Raises:
        SweepError: a malformed item, a key given twice, or no values.
    """
    grid: dict[str, list[str]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SweepError(f"--grid {item!r}: expected KEY=v1,v2,...")
        if key in grid:
            raise SweepError(f"--grid {key!r}: given twice")
        parts = split_values(values)
        if not parts:
            raise SweepError(f"--grid {key!r}: no values")
        if key.startswith("param.") and len(key) == len("param."):
            raise SweepError(f"--grid {item!r}: expected param.NAME=v1,v2,...")
        grid[key] = parts
    return grid


def grid_points(grid: Mapping[str, Sequence[str]]) -> list[dict[str, str]]:
    """The Cartesian product of the grids, in order (the last key varies fastest)."""
    keys = list(grid)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*grid.values())]


# -------------------------------------------------------------------------- the jobs


@dataclass(frozen=True, slots=True)
class SweepJob:
    """One run of a sweep; plain data, so that it pickles to any worker.

    Attributes:
        index: the run's number in the sweep (rows are written in completion order).
        level_raw: the level as a plain mapping, after ``--set``.
        level_file: the level's file, for the summary.
        controller: the controller spec as the user gave it.
        controller_path: the same spec with a file path made absolute, used where the
            given path does not resolve (a worker in another folder).
        params: controller parameters (``--param`` and the ``param.`` grids).
        grid: this grid point, key to value text.
        seed: the run's seed.
        randomize: randomisation options.
        backend: ``physics`` or ``kinematic``.
        duration_s: run length, or None for the level's [s].
        log_dir: where to write this run's log.csv and summary.json, or None.
    """

    index: int
    level_raw: dict[str, Any]
    level_file: str
    controller: str
    controller_path: str
    params: dict[str, Any]
    grid: dict[str, str]
    seed: int
    randomize: dict[str, float]
    backend: str
    duration_s: float | None
    log_dir: str | None = None


def job_level(job: SweepJob) -> tuple[Level, list[str]]:
    """The level of a job: ``level_raw``, the grid's level keys, then the randomisation."""
    from sandbox.world.level import apply_override, validate_level

    raw = copy.deepcopy(job.level_raw)
    for key, value in job.grid.items():
        if not key.startswith("param."):
            apply_override(raw, f"{key}={value}", source=job.level_file)
    level = validate_level(raw, source=job.level_file)
    return randomized_level(level, job.seed, job.randomize)


def job_params(job: SweepJob) -> dict[str, Any]:
    """The controller parameters of a job: ``--param`` then the ``param.`` grids."""
    from sandbox.world.level import parse_value

    params = dict(job.params)
    for key, value in job.grid.items():
        if key.startswith("param."):
            params[key.removeprefix("param.")] = parse_value(value)
    return params


def job_controller(job: SweepJob) -> str:
    """The job's controller spec, with the absolute file path where the given one fails."""
    from controllers.plugins import is_file_spec, split_spec

    controller = job.controller
    if is_file_spec(controller) and not Path(split_spec(controller)[0]).expanduser().is_file():
        controller = job.controller_path
    return controller


# ------------------------------------------------------------------------ the sweep


@dataclass
class SweepConfig:
    """What to sweep (the CLI's options; see the ``sandbox.tools.sweep`` docstring).

    Attributes:
        level_file: the level file.
        controller: the controller spec.
        seeds: number of seeds.
        first_seed: the first seed; None takes the level's.
        grid: key to value texts (``parse_grid``).
        randomize: randomisation options (``parse_randomize``).
        params: controller parameters for every run.
        overrides: ``--set`` items applied to the level first.
        backend: ``physics`` or ``kinematic``.
        duration_s: run length, or None for the level's [s].
        workers: worker processes (1: run in this process).
        executor: ``local`` (processes) or ``ray``.
        ray_address: Ray cluster address (None: ``ray.init()``'s default).
        ray_timeout_s: how long connecting to the Ray cluster may take [s].
        out_dir: output folder, or None to write nothing.
        logs: also write every run's log.csv and summary.json under ``out_dir/runs``.
        plots: draw ``errors.png``.
        batch: step up to this many runs of one grid point together in one pymunk space
            (``sandbox.tools.batch``; physics backend only; 0 or 1: one run at a time).
        start_method: how worker processes start (None: :func:`start_method`).
    """

    level_file: str
    controller: str
    seeds: int = 1
    first_seed: int | None = None
    grid: dict[str, list[str]] = field(default_factory=dict)
    randomize: dict[str, float] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    overrides: list[str] = field(default_factory=list)
    backend: str = "physics"
    duration_s: float | None = None
    workers: int = 1
    executor: str = "local"
    ray_address: str | None = None
    ray_timeout_s: float = 30.0
    out_dir: Path | None = None
    logs: bool = False
    plots: bool = True
    batch: int = 0
    start_method: str | None = None


def plan_jobs(config: SweepConfig) -> tuple[Level, list[SweepJob]]:
    """Check the configuration and list the jobs (before anything runs).

    Every grid point's level is validated and the controller is built with every grid
    point's parameters, so that bad input fails here, in one line, before any run.

    Raises:
        SandboxError: the level, a grid value, the controller or a parameter is invalid.
    """
    import tomllib

    from controllers import make_controller
    from controllers.plugins import portable_spec
    from sandbox.backends import BACKENDS
    from sandbox.sim.runner import controller_parameters
    from sandbox.sim.simulation import check_run
    from sandbox.world.level import apply_override, validate_level
    from sandbox.world.limits import MAX_SEED

    if config.seeds < 1:
        raise SweepError(f"--seeds: expected at least 1, got {config.seeds}")
    if config.workers < 1:
        raise SweepError(f"--workers: expected at least 1, got {config.workers}")
    if config.executor not in ("local", "ray"):
        raise SweepError(f"--executor: expected local or ray, got {config.executor!r}")
    BACKENDS.get(config.backend)
    if config.batch > 1 and config.backend != "physics":
        raise SweepError(f"--batch works with the physics backend, not {config.backend!r}")
    if config.batch < 0:
        raise SweepError(f"--batch: expected 0 or more, got {config.batch}")
    check_randomize(config.randomize)
    path = Path(config.level_file)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SweepError(f"{path}: no such level file") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise SweepError(f"{path}: cannot read: {exc}") from None
    for item in config.overrides:
        apply_override(raw, item, source=str(path))
    base = validate_level(raw, source=str(path))
    spec = portable_spec(config.controller)
    points = grid_points(config.grid)
    first = base.seed if config.first_seed is None else config.first_seed
    if first < 0 or first + config.seeds - 1 > MAX_SEED:
        raise SweepError(
            f"--first-seed: expected seeds in 0..2**63-1, got {first}..{first + config.seeds - 1}"
        )
    check_run(base, first, config.duration_s)  # --duration: positive, finite, not too long
    seeds = list(range(first, first + config.seeds))
    jobs: list[SweepJob] = []
    log_root = config.out_dir / "runs" if (config.logs and config.out_dir) else None
    for point in points:
        probe = SweepJob(
            0,
            raw,
            str(path),
            config.controller,
            spec,
            dict(config.params),
            point,
            first,
            {},
            config.backend,
            config.duration_s,
        )
        level, _ = job_level(probe)  # raises LevelError on a bad grid value
        make_controller(spec, controller_parameters(level, config.controller, job_params(probe)))
        for seed in seeds:
            index = len(jobs)
            jobs.append(
                replace(
                    probe,
                    index=index,
                    params=dict(config.params),
                    seed=seed,
                    randomize=dict(config.randomize),
                    log_dir=str(log_root / f"{index:05d}") if log_root else None,
                )
            )
    return base, jobs


def make_tasks(jobs: Sequence[SweepJob], batch: int) -> list[tuple[SweepJob, ...]]:
    """Jobs grouped for the workers: one per task, or up to ``batch`` of one grid point."""
    if batch <= 1:
        return [(job,) for job in jobs]
    tasks: list[tuple[SweepJob, ...]] = []
    for _, group in itertools.groupby(jobs, key=lambda j: json.dumps(j.grid, sort_keys=True)):
        members = list(group)
        tasks += [tuple(members[i : i + batch]) for i in range(0, len(members), batch)]
    return tasks
