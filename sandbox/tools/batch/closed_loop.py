"""Closed loop on batch physics: a controller on every robot, in lockstep.

:func:`run_batch` runs a controller on every robot of a
:class:`~sandbox.tools.batch.physics.BatchPhysics` and returns the same results
:func:`sandbox.sim.runner.run_level` would; ``skidsteer sweep --batch N`` uses it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from sandbox.tools.batch.physics import BatchPhysics
from sandbox.world.errors import LevelError
from sandbox.world.level import Level
from sandbox.world.types import WheelSpeeds

if TYPE_CHECKING:
    from sandbox.sim.runner import RunResult


def run_batch(
    levels: Sequence[Level],
    controller: str,
    *,
    params: dict[str, Any] | None = None,
    seeds: Sequence[int] | None = None,
    duration_s: float | None = None,
    level_file: str | None = None,
    vectorize: bool | None = None,
) -> list[RunResult]:
    """Run ``controller`` on every level in lockstep on one :class:`BatchPhysics`.

    Each robot has its own controller, reference, sensor and log, built and seeded as
    :class:`~sandbox.sim.simulation.Simulation` builds them, and its summary is the one
    :func:`sandbox.sim.runner.run_level` would write for the same level and seed on the
    ``physics`` backend (to round-off in the friction sums). A controller that raises or
    returns a bad command stops its own robot (its summary holds the ``error``); the
    others go on.

    Args:
        levels: one level per robot (compatible as :class:`BatchPhysics` requires, and
            with the same timing).
        controller: a controller spec (``controllers.make_controller``).
        params: controller parameters on top of each level's.
        seeds: one seed per robot (None: each level's own).
        duration_s: run length for every robot, or None for the levels' (equal) duration.
        level_file: recorded in the summaries.
        vectorize: passed to :class:`~sandbox.tools.batch.physics.BatchPhysics`.

    Returns:
        One :class:`~sandbox.sim.runner.RunResult` per robot, in order (its ``sim`` holds the
        log; ``sandbox.sim.runner.write_outputs`` writes it as ``run_level`` does).
    """
    import time

    from controllers import controller_params, make_controller
    from sandbox.sim.runner import RunResult, controller_parameters, make_summary
    from sandbox.sim.simulation import Simulation, command_to_wheels

    timings = {
        (lv.timing.control_hz, lv.timing.duration_s if duration_s is None else duration_s)
        for lv in levels
    }
    if len(timings) != 1:
        raise LevelError(
            "<batch>", "timing", "every level of a batch needs the same control rate and duration"
        )
    seeds = [lv.seed for lv in levels] if seeds is None else list(seeds)
    if len(seeds) != len(levels):
        raise ValueError(f"expected {len(levels)} seeds, got {len(seeds)}")
    try:
        batch = BatchPhysics(levels, vectorize=vectorize)
    except LevelError as exc:  # name the level's file, as run_level does
        if exc.source == "<level>" and level_file:
            raise LevelError(level_file, exc.key, exc.problem) from None
        raise
    sims: list[Simulation] = []
    ctrls = []
    for i, (level, seed) in enumerate(zip(levels, seeds, strict=True)):
        # A kinematic Simulation is cheap to build; its backend is swapped for the batch's
        # view of robot i, and it is reset again to observe that robot.
        sim = Simulation(level, backend="kinematic", seed=seed, duration_s=duration_s)
        sim.backend = batch.view(i)
        sim.backend_name = "physics"
        _observe(sim)
        ctrl = make_controller(controller, controller_parameters(level, controller, params))
        ctrl.reset(level.robot, sim.rng.controller)
        sims.append(sim)
        ctrls.append(ctrl)

    n = len(levels)
    substeps = sims[0].substeps
    errors: list[str | None] = [None] * n
    stopped_contacts: dict[int, int] = {}
    running = np.ones(n, dtype=bool)
    left, right = np.zeros(n), np.zeros(n)
    start = time.perf_counter()
    while running.any() and not sims[0].done:
        for i in np.flatnonzero(running).tolist():
            sim, ctrl = sims[i], ctrls[i]
            try:
                command = ctrl.control(sim.observation)
            except Exception as exc:  # a user's controller may raise anything
                errors[i] = f"controller {controller!r} raised at t = {sim.time:.3f} s: {exc!r}"
                running[i] = False
                stopped_contacts[i] = int(batch.contacts[i])
                continue
            try:
                wheels = command_to_wheels(command, sim.level)
            except ValueError as exc:
                errors[i] = f"controller {controller!r} at t = {sim.time:.3f} s: {exc}"
                running[i] = False
                stopped_contacts[i] = int(batch.contacts[i])
                continue
            _log_step(sim, wheels)
            left[i], right[i] = wheels.left, wheels.right
        # Stopped robots get zero commands (they stay in the space but are not logged).
        left[~running] = 0.0
        right[~running] = 0.0
        batch.advance(left, right, substeps)
        for i in np.flatnonzero(running).tolist():
            sims[i]._k += 1
            _observe(sims[i])
    wall = time.perf_counter() - start
    results = []
    for i, (sim, ctrl) in enumerate(zip(sims, ctrls, strict=True)):
        summary = make_summary(
            sim, controller, controller_params(ctrl), wall / n, errors[i], level_file
        )
        # A stopped robot's physics went on (commanded to rest); report its run's figures.
        summary["physics_steps"] = sim.step_index * substeps
        if i in stopped_contacts:
            summary["contact_steps"] = stopped_contacts[i]
        results.append(RunResult(summary, sim))
    return results


def _observe(sim: Any) -> None:
    """Refresh a batch member's observation (``Simulation._observe``) after the batch moved."""
    sim._observe()


def _log_step(sim: Any, wheels: WheelSpeeds) -> None:
    """Log one control step of a batch member as ``Simulation.step`` does, without advancing."""
    sim.log_step(wheels, "controller")
