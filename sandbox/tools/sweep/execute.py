"""Running a sweep's jobs: in this process, in worker processes or on a Ray cluster.

Worker processes are forked on Linux while the sweep runs no thread, else spawned: the
worker entry point (:func:`run_task`) and what it calls are top-level functions of
importable modules, so they pickle and are spawn-safe. With ``--batch N`` a worker steps up
to N runs of one grid point together in one pymunk space (``sandbox.tools.batch``).
:func:`run_sweep` writes each row to ``sweep.csv`` as its run finishes.
"""

from __future__ import annotations

import itertools
import sys
import time
from collections.abc import Callable, Generator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandbox.tools.sweep.outputs import METRIC_COLUMNS, CsvRows, SweepResult, columns, write_outputs
from sandbox.tools.sweep.plan import (
    SweepConfig,
    SweepJob,
    job_controller,
    job_level,
    job_params,
    make_tasks,
    plan_jobs,
)
from sandbox.world.errors import SandboxError, SweepError

if TYPE_CHECKING:  # numpy and the level schema load only when a sweep runs (CLI start-up)
    from sandbox.world.level import Level

Rows = Generator[dict[str, Any], None, None]
"""Rows of finished runs, in completion order."""


# ---------------------------------------------------------------------------- the rows


def _start_row(job: SweepJob) -> dict[str, Any]:
    return {"run": job.index, "seed": job.seed, **job.grid}


def _level_columns(row: dict[str, Any], level: Level, overrides: Sequence[str]) -> None:
    row["overrides"] = " ".join(overrides)
    row.update(
        start_x_m=level.start.x_m,
        start_y_m=level.start.y_m,
        start_theta_deg=level.start.theta_deg,
        mu_long=level.robot.mu_long,
        mu_lat=level.robot.mu_lat,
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
    from sandbox.sim.runner import run_level

    row = _start_row(job)
    try:
        level, overrides = job_level(job)
        _level_columns(row, level, overrides)
        result = run_level(
            level,
            controller=job_controller(job),
            params=job_params(job),
            backend=job.backend,
            seed=job.seed,
            duration_s=job.duration_s,
            plots=False,
            level_file=job.level_file,
            out_dir=Path(job.log_dir) if job.log_dir else None,
        )
    except SandboxError as exc:
        row.update(passed=False, error=str(exc))
        return row
    return _summary_columns(row, result.summary)


def run_batch_jobs(jobs: Sequence[SweepJob]) -> list[dict[str, Any]]:
    """Run jobs of one grid point together on one ``sandbox.tools.batch.BatchPhysics``.

    The rows are those :func:`run_job` would give (the batch follows single-robot physics
    runs exactly); a job whose level fails its checks gets an error row, the rest run.
    """
    from sandbox.sim.runner import write_outputs
    from sandbox.tools.batch import run_batch

    rows: list[dict[str, Any]] = []
    ready: list[tuple[SweepJob, Level, dict[str, Any]]] = []
    for job in jobs:
        row = _start_row(job)
        try:
            level, overrides = job_level(job)
            _level_columns(row, level, overrides)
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
            [level for _, level, _ in ready],
            job_controller(first),
            params=job_params(first),
            seeds=[job.seed for job, _, _ in ready],
            duration_s=first.duration_s,
            level_file=first.level_file,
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


def _ignore_sigint() -> None:
    """Worker initialiser: Ctrl-C is the main process's to handle; SIGTERM ends a worker.

    (A forked worker inherits the command line's SIGTERM handler, which would turn the
    pool's ``terminate()`` into a ``KeyboardInterrupt`` inside the worker.)
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


# ------------------------------------------------------------------------ the sweep


def run_sweep(config: SweepConfig, *, progress: bool = False) -> SweepResult:
    """Run a sweep, writing each row to ``sweep.csv`` as its run finishes.

    A ``KeyboardInterrupt`` (SIGINT, or SIGTERM through the command line) stops it with
    every executor, one worker included: the runs still going are abandoned, the
    finished ones are kept and the summary and Parquet file are written for them (the
    plot is skipped, to stop at once).
    """
    base, jobs = plan_jobs(config)
    out = config.out_dir
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    interrupted = False
    table: CsvRows | None = None
    stream, stop = _execute(jobs, config)  # before the progress bar's thread starts
    if out is not None:  # after connecting: a failed connection leaves no empty table
        out.mkdir(parents=True, exist_ok=True)
        table = CsvRows(out / "sweep.csv", columns(config))
    bar = _progress(len(jobs), progress, f"{base.name} {config.controller}")
    try:
        for row in stream:
            rows.append(row)
            if table is not None:
                table.write(row)
            bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        stop()  # stops the workers at once when interrupted
        bar.close()
        if table is not None:
            table.close()
    rows.sort(key=lambda r: int(r["run"]))
    if interrupted and out is not None:
        CsvRows.rewrite(out / "sweep.csv", columns(config), rows)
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


def execute_jobs(
    jobs: Sequence[SweepJob],
    *,
    workers: int = 1,
    executor: str = "local",
    ray_address: str | None = None,
) -> tuple[Rows, Callable[[], None]]:
    """Run jobs of any levels and controllers as a sweep runs its own (the leaderboard's).

    Returns the rows in completion order and a stopper.
    """
    config = SweepConfig(
        level_file="", controller="", workers=workers, executor=executor, ray_address=ray_address
    )
    return _execute(jobs, config)


# ------------------------------------------------------------------------ executors


def start_method() -> str:
    """How worker processes start: ``fork`` on Linux while only the main thread runs.

    Forked workers start at once, with the modules already imported (spawned ones take
    about 0.7 s to import numpy, scipy, pymunk and pydantic); elsewhere, or when a thread
    runs, ``spawn`` (the worker functions are top-level and spawn-safe).
    """
    import multiprocessing
    import threading

    if (
        sys.platform == "linux"
        and threading.active_count() == 1
        and "fork" in multiprocessing.get_all_start_methods()
    ):
        return "fork"
    return "spawn"


class _WorkerPool:
    """A process pool fed two tasks per worker at a time.

    A short queue lets an interrupted sweep stop at once: :meth:`stop` drops the queued
    tasks and terminates the workers (which ignore SIGINT).
    """

    def __init__(
        self,
        tasks: Sequence[tuple[SweepJob, ...]],
        batch: bool,
        workers: int,
        method: str | None = None,
    ) -> None:
        import multiprocessing
        from concurrent.futures import Future, ProcessPoolExecutor

        context = multiprocessing.get_context(method or start_method())
        workers = min(workers, len(tasks))
        self.batch = batch
        self.queue = iter(tasks)
        self.pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_ignore_sigint)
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


def _execute_ray(tasks: Sequence[tuple[SweepJob, ...]], batch: bool, config: SweepConfig) -> Rows:
    from sandbox.tools.sweep.cluster import connect_ray

    ray, started = connect_ray(config.ray_address, config.ray_timeout_s)
    return _ray_rows(ray, started, tasks, batch)


def _ray_rows(ray: Any, started: bool, tasks: Sequence[tuple[SweepJob, ...]], batch: bool) -> Rows:
    remote = ray.remote(num_cpus=1)(run_task)
    pending = [remote.remote(task, batch) for task in tasks]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    rows = ray.get(ref)
                except ray.exceptions.RayError as exc:  # e.g. a node that cannot import
                    lines = [ln for ln in str(exc).splitlines() if ln.strip()]
                    raise SweepError(
                        f"a Ray task failed: {lines[-1] if lines else type(exc).__name__}; "
                        "the rows written so far are kept"
                    ) from None
                yield from rows
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


# ------------------------------------------------------------------------ progress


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
