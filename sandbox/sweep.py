"""Monte Carlo sweeps: one level and controller over seeds, randomisations and grids.

``skidsteer sweep LEVEL --controller NAME`` runs every combination of

- a *grid* (``--grid KEY=v1,v2,...``, repeatable): KEY is a dotted level path, as for
  ``--set`` (``robot.mu_lat``, ``stones.0.x_m``), or ``param.NAME`` for a controller
  parameter; the grids' Cartesian product is swept;
- *seeds* (``--seeds N``: N consecutive seeds from ``--first-seed``, default the level's).
  The seed is the run's seed (the kinematic backend draws x_ICRv from it, eq. 17) and
  also drives the *randomisation* (``--randomize``), applied as level overrides:

  =====================  ===========================================================
  ``start_xy_m=S``       start x and y each get Gaussian noise of std S [m] (clipped
                         into the arena)
  ``start_theta_deg=S``  start heading gets Gaussian noise of std S [deg]
  ``mu_scale=S``         robot.mu_long and robot.mu_lat are both scaled by one factor
                         drawn uniformly from [1 - S, 1 + S] [-]
  ``stone_jitter_m=S``   every stone's x and y get Gaussian noise of std S [m]
                         (clipped into the arena)
  =====================  ===========================================================

  A bare name takes the default amount (``RANDOMIZE_OPTIONS``); the randomisation applies
  on top of the grid point (``mu_scale`` scales a gridded ``robot.mu_lat``). Each option draws from
  its own stream, ``default_rng([seed, RANDOMIZE_SALT, option index])``, so enabling one
  option does not change another's draws, and the same seed always gives the same
  level. Every row records the overrides it used (column ``overrides``): ``skidsteer run
  LEVEL --seed N --set ...`` with them repeats the run exactly.

Runs go to worker processes (``--workers K``, ``concurrent.futures``; forked on Linux
while the sweep runs no thread, else spawned: the worker functions are spawn-safe) or to
a Ray cluster (``--executor ray [--ray-address ADDR]``, the optional
``ray`` extra). With ``--batch N`` (physics backend) a worker steps up to N runs of one grid
point together in one pymunk space (``sandbox.batch``): the same rows, in less time. The
executor is called ``--executor`` because ``--backend`` already names the simulation
backend (``physics`` or ``kinematic``).

Outputs in ``--out``: ``sweep.csv`` (one row per run, written as each run finishes, so an
interrupted sweep keeps every finished run), ``sweep.parquet`` (when pyarrow is
installed), ``sweep.json`` (the configuration and per-grid-point statistics) and
``errors.png`` (the distributions of the error figures). Exit code: 0 every run passed
its level's criteria, 1 some did not (or stopped on an error), 2 bad input, 130
interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import copy
import csv
import itertools
import json
import math
import sys
import time
from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandbox.errors import SandboxError

if TYPE_CHECKING:  # numpy and the level schema load only when a sweep runs (CLI start-up)
    from sandbox.level import Level

RANDOMIZE_SALT = 0x5EED
"""Mixed into the randomisation seed so its streams differ from the run's own."""

RANDOMIZE_OPTIONS: dict[str, tuple[float, str]] = {
    "start_xy_m": (0.05, "Gaussian noise on the start x and y, std [m]"),
    "start_theta_deg": (10.0, "Gaussian noise on the start heading, std [deg]"),
    "mu_scale": (0.2, "mu_long and mu_lat scaled by one factor in [1 - S, 1 + S] [-]"),
    "stone_jitter_m": (0.02, "Gaussian noise on every stone's x and y, std [m]"),
}
"""Randomisation option: (default amount, meaning). The order fixes the stream index."""

METRIC_COLUMNS = (
    "max_position_error_m",
    "rms_position_error_m",
    "max_position_error_after_settle_m",
    "rms_position_error_after_settle_m",
    "final_position_error_m",
    "max_heading_error_rad",
    "rms_heading_error_rad",
    "settle_time_s",
    "control_effort_rad2ps2",
    "chattering_radps2",
    "contact_steps",
    "simulated_s",
    "wall_time_s",
)
"""Summary figures copied into each row (``sandbox.runner.make_summary``)."""

RUN_COLUMNS = (
    "start_x_m", "start_y_m", "start_theta_deg", "mu_long", "mu_lat", "x_icr_v_m",
)
"""Per-run inputs recorded in each row (after the grid and the randomisation)."""

EXIT_INTERRUPTED = 130


Rows = Generator[dict[str, Any], None, None]
"""Rows of finished runs, in completion order."""


class SweepError(SandboxError):
    """A sweep's configuration is invalid."""


# ----------------------------------------------------------------------- randomisation


def check_randomize(options: Mapping[str, float]) -> None:
    """Reject unknown randomisation names and negative amounts.

    Raises:
        SweepError: with the known names and a "did you mean".
    """
    import difflib

    for name, amount in options.items():
        if name not in RANDOMIZE_OPTIONS:
            close = difflib.get_close_matches(name, list(RANDOMIZE_OPTIONS), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SweepError(
                f"--randomize: unknown option {name!r}{hint} "
                f"(known: {', '.join(RANDOMIZE_OPTIONS)})"
            )
        if not (isinstance(amount, int | float) and math.isfinite(amount) and amount >= 0):
            raise SweepError(f"--randomize {name}: expected a number >= 0, got {amount!r}")
        if name == "mu_scale" and amount >= 1.0:
            raise SweepError(f"--randomize mu_scale: must be below 1, got {amount!r}")


def parse_randomize(items: Sequence[str]) -> dict[str, float]:
    """``--randomize`` arguments (``NAME=S`` or a bare ``NAME``, comma-separated) as a dict.

    >>> parse_randomize(["start_xy_m=0.1,mu_scale"])
    {'start_xy_m': 0.1, 'mu_scale': 0.2}
    """
    options: dict[str, float] = {}
    for item in items:
        for part in (p.strip() for p in item.split(",")):
            if not part:
                continue
            name, sep, value = part.partition("=")
            name = name.strip()
            if not sep:
                default = RANDOMIZE_OPTIONS.get(name)
                options[name] = default[0] if default else 0.0
                continue
            try:
                options[name] = float(value)
            except ValueError:
                raise SweepError(
                    f"--randomize {name}: expected a number, got {value.strip()!r}"
                ) from None
    check_randomize(options)
    return options


def randomize_overrides(level: Level, seed: int, options: Mapping[str, float]) -> list[str]:
    """The ``--set`` overrides that randomise ``level`` for ``seed`` (module docstring).

    Deterministic: the same level, seed and options always give the same overrides.

    >>> from sandbox.level import validate_level
    >>> lv = validate_level({"name": "d", "start": {"x_m": 1.0, "y_m": 1.0},
    ...     "trajectory": {"kind": "line", "start_m": [1.0, 1.0]}})
    >>> randomize_overrides(lv, 3, {"mu_scale": 0.1}) == randomize_overrides(lv, 3,
    ...     {"mu_scale": 0.1, "start_xy_m": 0.05})[-2:]
    True
    """
    import numpy as np

    check_randomize(options)
    width, height = level.arena.width_m, level.arena.height_m
    out: list[str] = []
    for index, name in enumerate(RANDOMIZE_OPTIONS):
        amount = options.get(name)
        if amount is None:
            continue
        rng = np.random.default_rng([seed, RANDOMIZE_SALT, index])
        if name == "start_xy_m":
            dx, dy = rng.normal(0.0, amount, 2) if amount > 0 else (0.0, 0.0)
            x = min(max(level.start.x_m + float(dx), 0.0), width)
            y = min(max(level.start.y_m + float(dy), 0.0), height)
            out += [f"start.x_m={x!r}", f"start.y_m={y!r}"]
        elif name == "start_theta_deg":
            d = float(rng.normal(0.0, amount)) if amount > 0 else 0.0
            out.append(f"start.theta_deg={level.start.theta_deg + d!r}")
        elif name == "mu_scale":
            factor = float(rng.uniform(1.0 - amount, 1.0 + amount))
            out += [f"robot.mu_long={level.robot.mu_long * factor!r}",
                    f"robot.mu_lat={level.robot.mu_lat * factor!r}"]
        elif name == "stone_jitter_m":
            for i, stone in enumerate(level.stones):
                dx, dy = rng.normal(0.0, amount, 2) if amount > 0 else (0.0, 0.0)
                x = min(max(stone.x_m + float(dx), 0.0), width)
                y = min(max(stone.y_m + float(dy), 0.0), height)
                out += [f"stones.{i}.x_m={x!r}", f"stones.{i}.y_m={y!r}"]
    return out


def apply_overrides(level: Level, overrides: Sequence[str], source: str = "<sweep>") -> Level:
    """``level`` with ``KEY=VALUE`` overrides applied and validated again."""
    from sandbox.level import apply_override, validate_level

    if not overrides:
        return level
    raw = level.model_dump(mode="json")
    for item in overrides:
        apply_override(raw, item, source=source)
    return validate_level(raw, source=source)


def randomized_level(
    level: Level, seed: int, options: Mapping[str, float]
) -> tuple[Level, list[str]]:
    """``level`` randomised for ``seed``, and the overrides that did it."""
    overrides = randomize_overrides(level, seed, options)
    return apply_overrides(level, overrides), overrides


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


# -------------------------------------------------------------------------- the runs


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
    from sandbox.level import apply_override, validate_level

    raw = copy.deepcopy(job.level_raw)
    for key, value in job.grid.items():
        if not key.startswith("param."):
            apply_override(raw, f"{key}={value}", source=job.level_file)
    level = validate_level(raw, source=job.level_file)
    return randomized_level(level, job.seed, job.randomize)


def job_params(job: SweepJob) -> dict[str, Any]:
    """The controller parameters of a job: ``--param`` then the ``param.`` grids."""
    from sandbox.level import parse_value

    params = dict(job.params)
    for key, value in job.grid.items():
        if key.startswith("param."):
            params[key.removeprefix("param.")] = parse_value(value)
    return params


def _controller_spec(job: SweepJob) -> str:
    """The job's controller spec, with the absolute file path where the given one fails."""
    from sandbox.plugins import is_file_spec, split_spec

    controller = job.controller
    if is_file_spec(controller) and not Path(split_spec(controller)[0]).expanduser().is_file():
        controller = job.controller_path
    return controller


def _start_row(job: SweepJob) -> dict[str, Any]:
    return {"run": job.index, "seed": job.seed, **job.grid}


def _level_columns(row: dict[str, Any], level: Level, overrides: Sequence[str]) -> None:
    row["overrides"] = " ".join(overrides)
    row.update(
        start_x_m=level.start.x_m, start_y_m=level.start.y_m,
        start_theta_deg=level.start.theta_deg,
        mu_long=level.robot.mu_long, mu_lat=level.robot.mu_lat,
    )


def _summary_columns(row: dict[str, Any], summary: Mapping[str, Any]) -> dict[str, Any]:
    for key in METRIC_COLUMNS:
        row[key] = summary.get(key)
    row["x_icr_v_m"] = summary.get("kinematic_x_icr_v_m")
    row["passed"] = bool(summary["passed"])
    row["error"] = summary.get("error")
    return row


def run_job(job: SweepJob) -> dict[str, Any]:
    """Run one job and return its row (a top-level function: worker processes pickle it).

    A problem with this run's level (a randomised friction that makes the physics step
    unstable, say) or a controller fault becomes the row's ``error``, not an exception.
    """
    from sandbox.runner import run_level

    row = _start_row(job)
    try:
        level, overrides = job_level(job)
        _level_columns(row, level, overrides)
        result = run_level(
            level, controller=_controller_spec(job), params=job_params(job),
            backend=job.backend, seed=job.seed, duration_s=job.duration_s, plots=False,
            level_file=job.level_file, out_dir=Path(job.log_dir) if job.log_dir else None,
        )
    except SandboxError as exc:
        row.update(passed=False, error=str(exc))
        return row
    return _summary_columns(row, result.summary)


def run_batch_jobs(jobs: Sequence[SweepJob]) -> list[dict[str, Any]]:
    """Run jobs of one grid point together on one ``sandbox.batch.BatchPhysics``.

    The rows are those :func:`run_job` would give (the batch follows single-robot physics
    runs exactly); a job whose level fails its checks gets an error row, the rest run.
    """
    from sandbox.backends.physics import check_stability
    from sandbox.batch import run_batch
    from sandbox.runner import write_outputs

    rows: list[dict[str, Any]] = []
    ready: list[tuple[SweepJob, Level, dict[str, Any]]] = []
    for job in jobs:
        row = _start_row(job)
        try:
            level, overrides = job_level(job)
            _level_columns(row, level, overrides)
            check_stability(level.robot, 1.0 / level.timing.physics_hz, job.level_file)
        except SandboxError as exc:
            row.update(passed=False, error=str(exc))
            rows.append(row)
            continue
        ready.append((job, level, row))
    if not ready:
        return rows
    first = ready[0][0]
    try:
        results = run_batch(
            [level for _, level, _ in ready], _controller_spec(first),
            params=job_params(first), seeds=[job.seed for job, _, _ in ready],
            duration_s=first.duration_s, level_file=first.level_file,
        )
    except SandboxError as exc:
        for _, _, row in ready:
            row.update(passed=False, error=str(exc))
            rows.append(row)
        return rows
    for (job, _, row), result in zip(ready, results, strict=True):
        if job.log_dir:
            write_outputs(result, Path(job.log_dir), plots=False)
        rows.append(_summary_columns(row, result.summary))
    return rows


def run_task(task: Sequence[SweepJob], batch: bool) -> list[dict[str, Any]]:
    """Worker entry point: one job alone, or a batch of jobs on one physics space."""
    if batch:
        return run_batch_jobs(task)
    return [run_job(job) for job in task]


def make_tasks(jobs: Sequence[SweepJob], batch: int) -> list[tuple[SweepJob, ...]]:
    """Jobs grouped for the workers: one per task, or up to ``batch`` of one grid point."""
    if batch <= 1:
        return [(job,) for job in jobs]
    tasks: list[tuple[SweepJob, ...]] = []
    for _, group in itertools.groupby(jobs, key=lambda j: json.dumps(j.grid, sort_keys=True)):
        members = list(group)
        tasks += [tuple(members[i:i + batch]) for i in range(0, len(members), batch)]
    return tasks


def _ignore_sigint() -> None:
    """Worker initialiser: Ctrl-C is the main process's to handle."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


# ------------------------------------------------------------------------ the sweep


@dataclass
class SweepConfig:
    """What to sweep (the CLI's options; see the module docstring).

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
        out_dir: output folder, or None to write nothing.
        logs: also write every run's log.csv and summary.json under ``out_dir/runs``.
        plots: draw ``errors.png``.
        batch: step up to this many runs of one grid point together in one pymunk space
            (``sandbox.batch``; physics backend only; 0 or 1: one run at a time).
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
    out_dir: Path | None = None
    logs: bool = False
    plots: bool = True
    batch: int = 0
    start_method: str | None = None


@dataclass
class SweepResult:
    """The rows of the runs that finished (sorted by run number) and the sweep's outputs."""

    config: SweepConfig
    rows: list[dict[str, Any]]
    total: int
    interrupted: bool
    wall_time_s: float
    files: list[Path] = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        """0 all passed, 1 some failed, 130 interrupted."""
        if self.interrupted:
            return EXIT_INTERRUPTED
        return 0 if all(r.get("passed") for r in self.rows) else 1


def plan_jobs(config: SweepConfig) -> tuple[Level, list[SweepJob]]:
    """Check the configuration and list the jobs (before anything runs).

    Every grid point's level is validated and the controller is built with every grid
    point's parameters, so that bad input fails here, in one line, before any run.

    Raises:
        SandboxError: the level, a grid value, the controller or a parameter is invalid.
    """
    import tomllib

    from controllers import make_controller
    from sandbox.backends import BACKENDS
    from sandbox.level import apply_override, validate_level
    from sandbox.plugins import portable_spec
    from sandbox.runner import controller_parameters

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
    seeds = list(range(first, first + config.seeds))
    jobs: list[SweepJob] = []
    log_root = config.out_dir / "runs" if (config.logs and config.out_dir) else None
    for point in points:
        probe = SweepJob(0, raw, str(path), config.controller, spec, dict(config.params),
                         point, first, {}, config.backend, config.duration_s)
        level, _ = job_level(probe)  # raises LevelError on a bad grid value
        make_controller(spec, controller_parameters(level, config.controller, job_params(probe)))
        for seed in seeds:
            index = len(jobs)
            jobs.append(SweepJob(
                index, raw, str(path), config.controller, spec, dict(config.params), point, seed,
                dict(config.randomize), config.backend, config.duration_s,
                str(log_root / f"{index:05d}") if log_root else None,
            ))
    return base, jobs


def columns(config: SweepConfig) -> list[str]:
    """The CSV columns, in order."""
    return ["run", "seed", *config.grid, *RUN_COLUMNS, *METRIC_COLUMNS, "passed", "error",
            "overrides"]


def run_sweep(config: SweepConfig, *, progress: bool = False) -> SweepResult:
    """Run a sweep, writing each row to ``sweep.csv`` as its run finishes.

    A ``KeyboardInterrupt`` stops it: the runs still going are abandoned, the finished
    ones are kept and the summary, Parquet file and plot are written for them.
    """
    base, jobs = plan_jobs(config)
    out = config.out_dir
    rows: list[dict[str, Any]] = []
    header = columns(config)
    start = time.perf_counter()
    interrupted = False
    handle = None
    writer: csv.DictWriter[str] | None = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        handle = (out / "sweep.csv").open("w", newline="", encoding="utf-8")
        writer = csv.DictWriter(handle, fieldnames=header, extrasaction="ignore")
        writer.writeheader()
        handle.flush()
    stream, stop = _execute(jobs, config)  # before the progress bar's thread starts
    bar = _progress(len(jobs), progress, f"{base.name} {config.controller}")
    try:
        for row in stream:
            rows.append(row)
            if writer is not None and handle is not None:
                writer.writerow({k: _cell(row.get(k)) for k in header})
                handle.flush()
            bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        stop()  # stops the workers at once when interrupted
        bar.close()
        if handle is not None:
            handle.close()
    rows.sort(key=lambda r: int(r["run"]))
    result = SweepResult(config, rows, len(jobs), interrupted, time.perf_counter() - start)
    if out is not None:
        result.files = write_outputs(result, base, out)
    return result


def _execute(jobs: Sequence[SweepJob], config: SweepConfig) -> tuple[Rows, Callable[[], None]]:
    """Rows in completion order (this process, worker processes or Ray), and a stopper.

    Worker processes are started here, before the caller starts any thread of its own
    (the progress bar's), so that on Linux they can be forked (module docstring).
    """
    tasks = make_tasks(jobs, config.batch)
    batch = config.batch > 1
    if config.executor == "ray":
        rows = _execute_ray(tasks, batch, config)
        return rows, rows.close
    if config.workers == 1 or len(tasks) == 1:
        local = (row for task in tasks for row in run_task(task, batch))
        return local, local.close
    pool = _WorkerPool(tasks, batch, config.workers, config.start_method)
    return pool.rows(), pool.stop


def start_method() -> str:
    """How worker processes start: ``fork`` on Linux while only the main thread runs.

    Forked workers start at once, with the modules already imported (spawned ones take
    about 0.7 s to import numpy, scipy, pymunk and pydantic); elsewhere, or when a thread
    runs, ``spawn`` (the worker functions are top-level and spawn-safe).
    """
    import multiprocessing
    import threading

    if (sys.platform == "linux" and threading.active_count() == 1
            and "fork" in multiprocessing.get_all_start_methods()):
        return "fork"
    return "spawn"


class _WorkerPool:
    """A process pool fed two tasks per worker at a time.

    A short queue lets an interrupted sweep stop at once: :meth:`stop` drops the queued
    tasks and terminates the workers (which ignore SIGINT).
    """

    def __init__(self, tasks: Sequence[tuple[SweepJob, ...]], batch: bool, workers: int,
                 method: str | None = None) -> None:
        import multiprocessing
        from concurrent.futures import Future, ProcessPoolExecutor

        context = multiprocessing.get_context(method or start_method())
        workers = min(workers, len(tasks))
        self.batch = batch
        self.queue = iter(tasks)
        self.pool = ProcessPoolExecutor(workers, mp_context=context,
                                        initializer=_ignore_sigint)
        self.pending: set[Future[list[dict[str, Any]]]] = set()
        self.finished = False
        self.stopped = False
        for task in itertools.islice(self.queue, 2 * workers):
            self.pending.add(self.pool.submit(run_task, task, batch))

    def rows(self) -> Rows:
        """Rows as tasks complete; the pool shuts down when all are done."""
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        try:
            while self.pending:
                done, self.pending = wait(self.pending, return_when=FIRST_COMPLETED)
                for task in itertools.islice(self.queue, len(done)):
                    self.pending.add(self.pool.submit(run_task, task, self.batch))
                for future in done:
                    try:
                        rows = future.result()
                    except BrokenProcessPool as exc:
                        raise SweepError(
                            f"a worker process died ({exc}); the rows written so far are kept"
                        ) from None
                    yield from rows
            self.finished = True
            self.pool.shutdown(wait=True)
        finally:
            self.stop()

    def stop(self) -> None:
        """Stop at once unless finished: terminate the workers and drop the queue."""
        if self.finished or self.stopped:
            return
        self.stopped = True
        processes: dict[int, Any] = getattr(self.pool, "_processes", None) or {}
        for process in list(processes.values()):
            process.terminate()
        self.pool.shutdown(wait=False, cancel_futures=True)


def _execute_ray(tasks: Sequence[tuple[SweepJob, ...]], batch: bool,
                 config: SweepConfig) -> Rows:
    try:
        import ray
    except ImportError:
        raise SweepError("--executor ray needs ray: pip install 'skidsteer[ray]'") from None
    started = False
    if not ray.is_initialized():
        ray.init(address=config.ray_address, log_to_driver=False)
        started = True
    remote = ray.remote(num_cpus=1)(run_task)
    pending = [remote.remote(task, batch) for task in tasks]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield from ray.get(ref)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return value


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, enabled: bool, label: str) -> Any:
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="run", disable=None)


# ---------------------------------------------------------------------------- outputs


def grid_label(row: Mapping[str, Any], keys: Sequence[str]) -> str:
    """A grid point as ``key=value`` pairs ('' without a grid)."""
    return " ".join(f"{k}={row.get(k)}" for k in keys)


def statistics(result: SweepResult) -> list[dict[str, Any]]:
    """Per grid point: run count, pass rate and the error figures' distribution."""
    import numpy as np

    keys = list(result.config.grid)
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in result.rows:
        groups.setdefault(grid_label(row, keys), []).append(row)
    stats = []
    for label, rows in groups.items():
        entry: dict[str, Any] = {
            "grid": {k: rows[0].get(k) for k in keys},
            "label": label,
            "runs": len(rows),
            "passed": sum(bool(r.get("passed")) for r in rows),
            "errors": sum(bool(r.get("error")) for r in rows),
        }
        for metric in ("max_position_error_after_settle_m", "rms_position_error_m",
                       "rms_heading_error_rad", "settle_time_s"):
            values = np.array([r[metric] for r in rows if r.get(metric) is not None], float)
            entry[metric] = None if values.size == 0 else {
                "mean": float(values.mean()),
                "median": float(np.median(values)),
                "p95": float(np.percentile(values, 95)),
                "max": float(values.max()),
                "n": int(values.size),
            }
        stats.append(entry)
    return stats


def write_outputs(result: SweepResult, base: Level, out: Path) -> list[Path]:
    """sweep.json, sweep.parquet (with pyarrow) and errors.png; sweep.csv is already there."""
    config = result.config
    files = [out / "sweep.csv"]
    summary = {
        "level": base.name,
        "level_file": config.level_file,
        "controller": config.controller,
        "backend": config.backend,
        "executor": config.executor,
        "workers": config.workers,
        "batch": config.batch,
        "seeds": config.seeds,
        "first_seed": base.seed if config.first_seed is None else config.first_seed,
        "grid": config.grid,
        "randomize": config.randomize,
        "params": config.params,
        "overrides": config.overrides,
        "runs_planned": result.total,
        "runs_finished": len(result.rows),
        "runs_passed": sum(bool(r.get("passed")) for r in result.rows),
        "runs_with_error": sum(bool(r.get("error")) for r in result.rows),
        "interrupted": result.interrupted,
        "wall_time_s": result.wall_time_s,
        "groups": statistics(result),
    }
    path = out / "sweep.json"
    path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    files.append(path)
    parquet = write_parquet(result.rows, columns(config), out / "sweep.parquet")
    if parquet is not None:
        files.append(parquet)
    if config.plots and result.rows:
        files.append(plot_distributions(result, out / "errors.png"))
    return files


def write_parquet(rows: Sequence[Mapping[str, Any]], names: Sequence[str],
                  path: Path) -> Path | None:
    """Write the rows as Parquet if pyarrow is importable; None if it is not."""
    try:
        import pyarrow as pa  # type: ignore[import-untyped, unused-ignore]
        import pyarrow.parquet as pq  # type: ignore[import-untyped, unused-ignore]
    except ImportError:
        return None
    data = {name: [row.get(name) for row in rows] for name in names}
    # A column may mix types (a grid over strings and numbers): store such ones as text.
    arrays = {}
    for name, values in data.items():
        try:
            arrays[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            arrays[name] = pa.array([None if v is None else str(v) for v in values])
    pq.write_table(pa.table(arrays), path)
    return path


def plot_distributions(result: SweepResult, path: Path) -> Path:
    """Box plots (one per grid point) with every run's value: position and heading errors."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(result.config.grid)
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in result.rows:
        groups.setdefault(grid_label(row, keys) or "all runs", []).append(row)
    panels = (
        ("max_position_error_after_settle_m", "max position error after settle [cm]", 100.0),
        ("rms_position_error_m", "RMS position error [cm]", 100.0),
        ("rms_heading_error_rad", "RMS heading error [deg]", math.degrees(1.0)),
    )
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4.4), dpi=110)
    rng = np.random.default_rng(0)  # jitter of the dots only
    for ax, (metric, label, scale) in zip(axes, panels, strict=True):
        data = [np.array([r[metric] * scale for r in rows if r.get(metric) is not None])
                for rows in groups.values()]
        positions = np.arange(1, len(data) + 1)
        non_empty = [d if d.size else np.array([np.nan]) for d in data]
        ax.boxplot(non_empty, positions=positions, widths=0.5, showfliers=False)
        for x, values in zip(positions, data, strict=True):
            ax.plot(x + rng.uniform(-0.15, 0.15, values.size), values, ".", alpha=0.5,
                    ms=4, color="tab:blue")
        ax.set_xticks(positions, list(groups), rotation=30 if len(groups) > 1 else 0,
                      ha="right" if len(groups) > 1 else "center", fontsize=7)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
    level = Path(result.config.level_file).stem
    fig.suptitle(f"{level}, {result.config.controller}, {result.config.backend}: "
                 f"{len(result.rows)} runs", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


# -------------------------------------------------------------------------------- CLI


def add_sweep_command(sub: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to ``skidsteer``'s subparsers; returns its parser."""
    names = ", ".join(f"{k} (default {v[0]:g})" for k, v in RANDOMIZE_OPTIONS.items())
    sweep: argparse.ArgumentParser = sub.add_parser(
        "sweep",
        help="Monte Carlo over seeds, randomisations and parameter grids, in parallel",
        description="Run one level and controller over seeds, randomisations and grids of "
        "level fields or controller parameters, in parallel. Writes sweep.csv (a row per "
        "run, as runs finish), sweep.parquet (with pyarrow), sweep.json and errors.png. "
        "Exit code 0 when every run passed, 1 when some did not, 2 on bad input, 130 when "
        "interrupted (finished runs are kept).",
    )
    sweep.add_argument("level", help="a level file, or the name of a shipped level")
    sweep.add_argument("--controller", "-c", help="controller name or FILE.py:CLASS / "
                       "MODULE:CLASS (default: the level's)")
    sweep.add_argument("--seeds", "-n", type=int, default=1, metavar="N",
                       help="number of seeds (default 1)")
    sweep.add_argument("--first-seed", type=int, metavar="S",
                       help="first seed (default: the level's seed)")
    sweep.add_argument("--grid", "-g", action="append", default=[], metavar="KEY=V1,V2,...",
                       help="sweep a level field (dotted path, as --set) or a controller "
                       "parameter (param.NAME) over values; repeat for a product")
    sweep.add_argument("--randomize", "-r", action="append", default=[],
                       metavar="NAME[=S],...", help=f"randomise from the seed: {names}")
    sweep.add_argument("--param", "-p", action="append", default=[], metavar="NAME=VALUE",
                       help="controller parameter for every run")
    sweep.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override a level field for every run")
    sweep.add_argument("--backend", "-b", default="physics",
                       help="simulation backend: physics (default) or kinematic")
    sweep.add_argument("--duration", type=float, metavar="S", help="run length [s]")
    sweep.add_argument("--workers", "-j", type=int, default=1, metavar="K",
                       help="worker processes (default 1)")
    sweep.add_argument("--executor", choices=("local", "ray"), default="local",
                       help="local processes (default) or a Ray cluster")
    sweep.add_argument("--ray-address", metavar="ADDR",
                       help="Ray cluster address (default: RAY_ADDRESS or a local Ray)")
    sweep.add_argument("--out", "-o", metavar="DIR",
                       help="output folder (default: runs/sweep-LEVEL-CONTROLLER-BACKEND)")
    sweep.add_argument("--logs", action="store_true",
                       help="also keep every run's log.csv and summary.json (out/runs/)")
    sweep.add_argument("--batch", type=int, default=0, metavar="N",
                       help="step up to N runs of a grid point together in one pymunk space "
                       "(physics backend; same results, less time per run)")
    sweep.add_argument("--no-plots", action="store_true", help="skip errors.png")
    sweep.add_argument("--quiet", "-q", action="store_true", help="no progress bar or table")
    sweep.set_defaults(func=cmd_sweep)
    return sweep


def cmd_sweep(args: argparse.Namespace) -> int:
    """``skidsteer sweep``: returns the exit code."""
    from sandbox.cli import resolve_level
    from sandbox.level import load_level
    from sandbox.plugins import controller_label

    path = resolve_level(args.level)
    level = load_level(path, args.set)
    controller = args.controller or level.controller.name
    out = (Path(args.out) if args.out else
           Path("runs") / f"sweep-{level.name}-{controller_label(controller)}-{args.backend}")
    config = SweepConfig(
        level_file=str(path), controller=controller, seeds=args.seeds,
        first_seed=args.first_seed, grid=parse_grid(args.grid),
        randomize=parse_randomize(args.randomize), params=parse_params(args.param),
        overrides=list(args.set), backend=args.backend, duration_s=args.duration,
        workers=args.workers, executor=args.executor, ray_address=args.ray_address,
        out_dir=out, logs=args.logs, plots=not args.no_plots, batch=args.batch,
    )
    result = run_sweep(config, progress=not args.quiet)
    if not args.quiet:
        print(format_table(result))
    if result.interrupted:
        print(f"skidsteer: interrupted: {len(result.rows)} of {result.total} runs finished "
              f"and kept in {out / 'sweep.csv'}", file=sys.stderr)
    return result.exit_code


def parse_params(items: Sequence[str]) -> dict[str, Any]:
    """``--param NAME=VALUE`` items as a mapping (values parsed as TOML, as ``--set``)."""
    from sandbox.level import parse_value

    params: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SweepError(f"--param {item!r}: expected NAME=VALUE")
        params[key.strip()] = parse_value(value.strip())
    return params


def format_table(result: SweepResult) -> str:
    """A short text table: one line per grid point."""

    def cm(entry: Mapping[str, Any] | None, key: str) -> str:
        return "n/a" if entry is None else f"{100 * entry[key]:.2f}"

    lines = [
        f"{'grid point':<32} {'runs':>5} {'passed':>7} {'err':>4} "
        f"{'max-after-settle [cm] p50/p95/max':>34} {'rms [cm] mean':>14}",
    ]
    for g in statistics(result):
        after = g["max_position_error_after_settle_m"]
        rms = g["rms_position_error_m"]
        spread = "n/a" if after is None else (
            f"{cm(after, 'median')}/{cm(after, 'p95')}/{cm(after, 'max')}")
        lines.append(f"{(g['label'] or 'all runs')[:32]:<32} {g['runs']:>5} {g['passed']:>7} "
                     f"{g['errors']:>4} {spread:>34} {cm(rms, 'mean'):>14}")
    out = result.config.out_dir
    lines.append(f"{sum(bool(r.get('passed')) for r in result.rows)}/{len(result.rows)} runs "
                 f"passed in {result.wall_time_s:.1f} s" + (f" -> {out}" if out else ""))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sandbox.sweep``: the ``sweep`` subcommand on its own."""
    parser = argparse.ArgumentParser(prog="skidsteer")
    add_sweep_command(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["sweep", *(sys.argv[1:] if argv is None else argv)])
    try:
        code: int = args.func(args)
    except SandboxError as exc:
        print(f"skidsteer: error: {exc}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
