"""Speed of the physics backend against a bare pymunk loop on the same space.

Run with ``pytest benchmarks/ --benchmark-only``. The bare loop is the floor: the same
body, walls and stones, the body state read once per step (position, velocity, angle,
angular velocity), one force and one torque set, ``space.step``. The goal: a whole 60 s
``paper-circle-stones`` run with ``smc1`` takes at most 0.5 x the time of 30,000 bare
steps, reported with its pose error against the converged physics (``test_whole_run``).
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from sandbox.backends.physics import PhysicsBackend
from sandbox.world.level import Level, validate_level
from sandbox.world.types import Pose, WheelSpeeds

STEPS = 5000
"""Physics steps per benchmark round (20 s at 250 Hz)."""

ROUNDS = 30


def bench_level() -> Level:
    """The RP6 (8 contact points) in the walled testbed with stones off its circle."""
    return validate_level(
        {
            "name": "bench",
            "start": {"x_m": 1.2, "y_m": 1.0},
            "trajectory": {"kind": "line", "start_m": [0.0, 0.0]},
            "stones": [
                {"kind": "bump", "x_m": 0.3, "y_m": 0.3},
                {"kind": "rock", "x_m": 2.1, "y_m": 0.3},
                {"kind": "rock", "x_m": 0.3, "y_m": 2.4, "mass_kg": 0.2},
            ],
        }
    )


@pytest.fixture
def backend() -> PhysicsBackend:
    backend = PhysicsBackend(bench_level(), np.random.default_rng(0))
    assert backend.spec.contacts_per_track == 4
    return backend


def start(backend: PhysicsBackend) -> None:
    backend.reset(Pose(*bench_level().start_pose_rad))


def bare_setup(backend: PhysicsBackend) -> None:
    start(backend)
    body = backend._body
    body.velocity = (0.2, 0.0)
    body.angular_velocity = 0.4


def bare_loop(backend: PhysicsBackend) -> None:
    """The floor: read the state once, set one force and one torque, step."""
    body, step, dt = backend._body, backend._space.step, backend.dt
    mass = body.mass
    for _ in range(STEPS):
        _position = body.position
        vx, vy = body.velocity
        _angle = body.angle
        w = body.angular_velocity
        body.force = (-mass * w * vy, mass * w * vx)  # centripetal: drive a circle
        body.torque = 0.0
        step(dt)


def test_bare_pymunk_loop(benchmark: Any, backend: PhysicsBackend, record_steps: Any) -> None:
    benchmark.pedantic(
        bare_loop,
        args=(backend,),
        setup=lambda: bare_setup(backend),
        rounds=ROUNDS,
        warmup_rounds=2,
        iterations=1,
    )
    assert backend.contacts == 0
    record_steps("bare", benchmark, STEPS)


def test_backend_advance(benchmark: Any, backend: PhysicsBackend, record_steps: Any) -> None:
    command = WheelSpeeds(8.0, 10.0)
    benchmark.pedantic(
        backend.advance,
        args=(command, STEPS),
        setup=lambda: start(backend),
        rounds=ROUNDS,
        warmup_rounds=2,
        iterations=1,
    )
    assert backend.contacts == 0 and backend.physics_steps == STEPS
    record_steps("advance", benchmark, STEPS)


def test_backend_with_controller_and_logging(
    benchmark: Any, backend: PhysicsBackend, record_steps: Any
) -> None:
    substeps = 10  # 50 Hz control at 500 Hz physics
    log: list[tuple[float, float, float, float]] = []

    def run() -> None:
        log.clear()
        command = WheelSpeeds(8.0, 10.0)
        for _ in range(STEPS // substeps):
            backend.advance(command, substeps)
            state = backend.state()
            # A cheap unicycle-style controller and one log row.
            heading_error = math.sin(0.4 * state.t - state.pose.theta)
            command = WheelSpeeds(8.0 - 0.5 * heading_error, 10.0 + 0.5 * heading_error)
            log.append((state.t, state.pose.x, state.pose.y, state.pose.theta))

    benchmark.pedantic(run, setup=lambda: start(backend), rounds=ROUNDS, warmup_rounds=2)
    assert len(log) == STEPS // substeps and backend.contacts == 0
    record_steps("runner", benchmark, STEPS)


def test_one_physics_step(benchmark: Any, backend: PhysicsBackend, record_steps: Any) -> None:
    command = WheelSpeeds(8.0, 10.0)
    backend.advance(command, 100)
    benchmark(backend.advance, command, 1)
    record_steps("single step", benchmark, 1)


def test_ratio_interleaved(
    benchmark: Any, backend: PhysicsBackend, results: dict[str, float]
) -> None:
    """Bare and backend rounds alternate, so that load changes on the machine hit both."""
    command = WheelSpeeds(8.0, 10.0)
    times: dict[str, list[float]] = {"bare": [], "backend": []}

    def timed(name: str, setup: Callable[[], None], run: Callable[[], None]) -> None:
        setup()
        t0 = time.perf_counter()
        run()
        times[name].append(time.perf_counter() - t0)

    def pair() -> None:
        timed("bare", lambda: bare_setup(backend), lambda: bare_loop(backend))
        timed("backend", lambda: start(backend), lambda: backend.advance(command, STEPS))

    benchmark.pedantic(pair, rounds=ROUNDS, warmup_rounds=2, iterations=1)
    bare = statistics.median(times["bare"][2:])
    advance = statistics.median(times["backend"][2:])
    ratio = advance / bare
    benchmark.extra_info.update(
        bare_steps_per_s=STEPS / bare, backend_steps_per_s=STEPS / advance, ratio=ratio
    )
    results["bare, alt."] = STEPS / bare
    results["advance, alt."] = STEPS / advance
    assert ratio > 0.0


def converged_gap(level: Any, controller: str) -> tuple[float, float]:
    """Largest and final distance [m] between the run's true path and the converged one.

    The converged run is the same level and controller at 8000 Hz with v_eps = 0.2 mm/s;
    both logs hold the true pose at the same control steps.
    """
    from sandbox.sim.runner import run_level

    fine = level.model_copy(
        update={
            "timing": level.timing.model_copy(update={"physics_hz": 8000.0}),
            "robot": level.robot.model_copy(update={"slip_epsilon_mps": 0.0002}),
        }
    )
    paths = []
    for lv in (level, fine):
        sim = run_level(lv, controller=controller, plots=False).sim
        cols = list(sim.log.columns())
        arr = sim.log.array()
        paths.append(arr[:, [cols.index("x"), cols.index("y")]])
    gap = np.hypot(*(paths[0] - paths[1]).T)
    return float(gap.max()), float(gap[-1])


@pytest.mark.parametrize("level_name", ["paper-circle", "paper-circle-stones"])
@pytest.mark.parametrize("controller", ["smc1", "icr-smc"])
def test_whole_run(
    benchmark: Any,
    backend: PhysicsBackend,
    results: dict[str, float],
    controller: str,
    level_name: str,
    whole_runs: dict[str, tuple[float, float, float]],
) -> None:
    """A real headless run of the level (60 s), the controller at 50 Hz, the reference,
    the log, the summary; no files (those are written once, after).

    Each round times a bare pymunk loop of 30,000 minimal steps (one body, one force and
    one torque set per step) and then the run, so that the machine's load changes hit
    both; the ratio is of the two medians (goal: the run takes at most 0.5 x the bare
    steps). The run's pose error against the converged physics is reported with it.
    """
    from sandbox.sim.runner import run_level
    from sandbox.world.level import load_level
    from tests.conftest import LEVELS

    level = load_level(LEVELS / f"{level_name}.toml")
    run_level(level, controller=controller, plots=False)  # warm caches (ICR identification)
    times: dict[str, list[float]] = {"bare": [], "run": []}
    steps: list[int] = []

    def pair() -> None:
        bare_setup(backend)
        t0 = time.perf_counter()
        for _ in range(30000 // STEPS):
            bare_loop(backend)
        times["bare"].append(time.perf_counter() - t0)
        result = run_level(level, controller=controller, plots=False)
        times["run"].append(result.summary["wall_time_s"])
        steps.append(result.summary["physics_steps"])

    benchmark.pedantic(pair, rounds=9, warmup_rounds=1, iterations=1)
    assert set(steps) == {round(level.timing.duration_s * level.timing.physics_hz)}
    bare = statistics.median(times["bare"][1:])
    run = statistics.median(times["run"][1:])
    worst, final = converged_gap(level, controller)
    benchmark.extra_info.update(
        bare_steps_per_s=30000 / bare,
        run_steps_per_s=steps[0] / run,
        ratio=run / bare,
        max_gap_to_converged_m=worst,
        final_gap_to_converged_m=final,
    )
    results[f"bare ({level_name} {controller})"] = 30000 / bare
    results[f"run {level_name} {controller}"] = steps[0] / run
    whole_runs[f"{level_name} {controller}"] = (run / bare, worst, final)
