"""Headless level runs: the control loop, the outputs (log, summary, plots), exit codes.

``run_level`` steps a :class:`~sandbox.sim.simulation.Simulation` with a controller until the
level's duration, then writes into the output folder:

- ``log.csv``: one row per control step (columns in ``sandbox.sim.log.COLUMNS``, then
  the controller's own ``log_columns`` if it declares any);
- ``summary.json``: the run's identity, timing and error figures, the criteria and
  ``passed``; ``error`` holds the message when the run stopped early;
- ``trajectory.png`` and ``errors.png`` (unless plots are off).

A run that fails midway (a controller that raises or returns a non-finite command)
stops there and still writes its log and summary. With an output folder the log is
written as the run goes (``log.csv`` grows row by row, and the rows are not kept in
memory, see ``sandbox.sim.log``). SIGINT or SIGTERM (``KeyboardInterrupt``) stops a run
too: its log and summary are written, then :class:`RunInterrupted` is raised.

``summary.json`` records what a rerun needs (``skidsteer run --from summary.json``):
the resolved level after every ``--set`` (``level_resolved``), the overrides, the
controller spec and every one of its parameters (from its ``Params`` model), backend,
seed, run length, the package version and, in a git checkout, the commit.
"""

from __future__ import annotations

import json
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from controllers import Controller, controller_params, make_controller
from controllers.base import resolved_params
from controllers.plugins import portable_spec, resolve_controller
from sandbox.sim.metrics import check_criteria, estimate_metrics, tracking_metrics
from sandbox.sim.simulation import CommandError, Simulation
from sandbox.world.errors import LevelError
from sandbox.world.level import Level

if TYPE_CHECKING:
    from sandbox.outputs.video import FrameFormat

EXIT_PASSED = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_ABORTED = 3


class RunInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a run; its log and summary were written first."""

    def __init__(self, message: str, result: RunResult) -> None:
        super().__init__(message)
        self.result = result


@dataclass
class RunResult:
    """What a run produced."""

    summary: dict[str, Any]
    sim: Simulation
    out_dir: Path | None = None
    files: list[Path] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """Whether every criterion held and the run completed."""
        return bool(self.summary["passed"])

    @property
    def exit_code(self) -> int:
        """0 passed, 1 criteria failed, 3 the run stopped on an error."""
        if self.summary.get("error"):
            return EXIT_ABORTED
        return EXIT_PASSED if self.passed else EXIT_FAILED


def controller_parameters(level: Level, name: str, params: dict[str, Any] | None) -> dict[str, Any]:
    """The parameters for controller ``name``: the level's, then ``params`` on top.

    The level's ``controller.params`` belong to its default controller
    (``controller.name``); ``controller.tuning.<name>`` tables give any controller's.
    """
    merged: dict[str, Any] = {}
    if name == level.controller.name:
        merged.update(level.controller.params)
    merged.update(level.controller.tuning.get(name, {}))
    merged.update(params or {})
    return merged


def run_level(
    level: Level,
    *,
    controller: str | Controller | None = None,
    params: dict[str, Any] | None = None,
    backend: str = "physics",
    seed: int | None = None,
    duration_s: float | None = None,
    out_dir: Path | None = None,
    plots: bool = True,
    progress: bool = False,
    level_file: str | None = None,
    video: Path | None = None,
    frames_dir: Path | None = None,
    frame_format: FrameFormat | None = None,
    overrides: list[str] | None = None,
) -> RunResult:
    """Run ``level`` headless and (when ``out_dir`` is given) write its outputs.

    Args:
        level: the validated level.
        controller: a registered name, a controller object, or None for the level's.
        params: controller parameters on top of the level's (only with a name).
        backend: ``physics`` or ``kinematic``.
        seed: the run's seed (None: the level's).
        duration_s: overrides the level's duration [s].
        out_dir: where to write log.csv, summary.json and the plots.
        plots: whether to draw the plots.
        progress: show a progress bar on stderr.
        level_file: the level's path, recorded in the summary.
        video: also record the overhead camera's view as this .mp4 or .gif.
        frames_dir: also write every camera frame as a PNG, with frames.csv.
        frame_format: how to write those frames (None: PNG at the default level).
        overrides: the ``--set`` items ``level`` was loaded with, for the summary.

    Raises:
        RunInterrupted: SIGINT or SIGTERM stopped the run (after its outputs were written).
    """
    if controller is None or isinstance(controller, str):
        name = controller or level.controller.name
        merged = controller_parameters(level, name, params)
        ctrl = make_controller(name, merged)
        every_param = resolved_params(resolve_controller(name), merged)
    else:
        name = type(controller).__name__
        ctrl = controller
        every_param = controller_params(ctrl)
    try:
        sim = Simulation(level, backend=backend, seed=seed, duration_s=duration_s)
    except LevelError as exc:  # a backend's check of the level: name the level's file
        if exc.source == "<level>" and level_file:
            raise LevelError(level_file, exc.key, exc.problem) from None
        raise
    error: str | None = None
    try:
        ctrl.reset(level.robot, sim.rng.controller)
    except Exception as exc:  # a user's controller may raise anything
        error = f"controller {name!r} raised in reset at t = 0.000 s: {exc!r}"
    camera = None
    if video is not None or frames_dir is not None:
        from sandbox.outputs.video import camera_recorder  # OpenCV only when it is needed

        camera = camera_recorder(sim, video, frames_dir, frame_format)
        camera.capture()

    declared = tuple(getattr(ctrl, "log_columns", ()))
    extra_columns = tuple(name for name, _ in declared)
    log_values = getattr(ctrl, "log_values", None) if extra_columns else None
    sim.log.set_extra_columns(extra_columns, [str(label) for _, label in declared])
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        sim.log.stream_csv(out_dir / "log.csv")
    obs = sim.observation
    bar = _progress_bar(sim.total_steps, level.name) if progress else None
    wall_start = time.perf_counter()
    interrupted = False
    try:
        while error is None and not sim.done:
            try:
                command = ctrl.control(obs)
            except Exception as exc:  # a user's controller may raise anything
                error = f"controller {name!r} raised at t = {sim.time:.3f} s: {exc!r}"
                break
            try:
                extras = log_values() if log_values is not None else None
            except Exception as exc:  # a user's controller may raise anything
                error = f"controller {name!r} raised in log_values at t = {sim.time:.3f} s: {exc!r}"
                break
            try:
                obs = sim.step(command)
                if extras is not None:
                    sim.log.append_extras(extras)
            except CommandError as exc:
                error = f"controller {name!r} at t = {sim.time:.3f} s: {exc}"
                break
            except Exception as exc:  # keep what was computed even if the simulation fails
                error = f"simulation failed at t = {sim.time:.3f} s: {exc!r}"
                break
            if camera is not None:
                camera.capture()
            if bar is not None and sim.step_index % 50 == 0:
                bar.update(50)
    except KeyboardInterrupt:
        error = f"interrupted at t = {sim.time:.3f} s"
        interrupted = True
    finally:
        wall = time.perf_counter() - wall_start
        if bar is not None:
            bar.close()
        if camera is not None:
            camera.close()

    summary = make_summary(sim, name, every_param, wall, error, level_file)
    if interrupted:  # the signal may have come between a step's log row and its advance
        summary["control_steps"] = len(sim.log)
    outside = sim.reference_outside_arena()
    summary.update(
        warnings=[outside] if outside else [],
        interrupted=interrupted,
        controller_spec=portable_spec(name) if isinstance(controller, str | None) else None,
        overrides=list(overrides or []),
        level_resolved=level.model_dump(mode="json"),
    )
    if out_dir is not None:
        summary.update(provenance())
    result = RunResult(summary, sim, out_dir)
    if out_dir is not None:
        result.files = write_outputs(result, out_dir, plots=plots and not interrupted)
    else:
        sim.log.close()
    if interrupted:
        kept = f"; log and summary kept in {out_dir}" if out_dir is not None else ""
        raise RunInterrupted(f"{error}{kept}", result)
    return result


def provenance() -> dict[str, Any]:
    """The package version and, when it runs from a git checkout, the commit."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        package_version: str | None = version("skidsteer")
    except PackageNotFoundError:  # pragma: no cover - run from a bare source tree
        package_version = None
    source = Path(__file__).resolve().parent.parent.parent
    commit = None
    if (source / ".git").exists():
        try:
            done = subprocess.run(
                ["git", "-C", str(source), "rev-parse", "HEAD"],
                capture_output=True,
                text=True,
                timeout=5,
                check=False,
            )
            commit = done.stdout.strip() or None if done.returncode == 0 else None
        except (OSError, subprocess.SubprocessError):
            commit = None
    return {"package_version": package_version, "git_commit": commit}


def make_summary(
    sim: Simulation,
    controller: str,
    params: dict[str, Any],
    wall_time_s: float,
    error: str | None,
    level_file: str | None,
) -> dict[str, Any]:
    """The summary.json content."""
    level = sim.level
    columns = sim.log.columns()
    steps = sim.backend.physics_steps
    summary: dict[str, Any] = {
        "level": level.name,
        "level_file": level_file,
        "controller": controller,
        "controller_params": params,
        "backend": sim.backend_name,
        "sensor": level.sensor.kind,
        "seed": sim.seed,
        "duration_s": sim.duration_s,
        "simulated_s": sim.time,
        "physics_hz": level.timing.physics_hz,
        "control_hz": level.timing.control_hz,
        "physics_steps": steps,
        "control_steps": sim.step_index,
        "wall_time_s": wall_time_s,
        "physics_steps_per_s": steps / wall_time_s if wall_time_s > 0 else None,
        "contact_steps": sim.backend.contacts,
    }
    x_icr_v = getattr(sim.backend, "x_icr_v", None)
    if x_icr_v is not None:
        summary["kinematic_x_icr_v_m"] = x_icr_v
    if len(sim.log):
        summary.update(tracking_metrics(columns, level.criteria))
        if level.sensor.kind == "vision":
            summary.update(estimate_metrics(columns))
            summary["camera_frames"] = getattr(sim.sensor, "frames_released", None)
            summary["detection_rate"] = getattr(sim.sensor, "detection_rate", None)
        results = check_criteria(summary, level.criteria)
    else:
        results = []
    summary["criteria"] = {
        r.name: {"limit": r.limit, "value": r.value, "passed": r.passed} for r in results
    }
    summary["error"] = error
    summary["passed"] = error is None and all(r.passed for r in results) and len(sim.log) > 0
    return summary


def write_outputs(result: RunResult, out_dir: Path, *, plots: bool = True) -> list[Path]:
    """Write log.csv, summary.json and (optionally) the plots; return the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / "log.csv"
    result.sim.log.write_csv(log_path)  # finishes the file when it was streamed there
    files = [log_path]
    summary_path = out_dir / "summary.json"
    summary_path.write_text(json.dumps(result.summary, indent=2) + "\n", encoding="utf-8")
    files.append(summary_path)
    if plots and len(result.sim.log):
        from sandbox.outputs.plots import (  # matplotlib is slow to import
            plot_errors,
            plot_trajectory,
        )

        files.append(plot_trajectory(result.sim, result.summary, out_dir / "trajectory.png"))
        files.append(plot_errors(result.sim, result.summary, out_dir / "errors.png"))
        if result.sim.log.extra_names:
            from sandbox.outputs.plots import plot_extras

            files.append(plot_extras(result.sim, result.summary, out_dir / "controller.png"))
    return files


def _progress_bar(total: int, label: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="step", leave=False, disable=None)
