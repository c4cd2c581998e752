"""The simulation of one level, stepped at the control rate.

Timing is fixed-step and multi-rate: the backend integrates at
``timing.physics_hz``; the controller is asked for a command at ``timing.control_hz``
and its command is held (zero-order hold) over ``timing.substeps`` physics steps.

One run uses one seed. Its random streams are spawned from
``numpy.random.SeedSequence(seed)`` in a fixed order (backend, controller, sensor), so
the same level, controller and seed give bit-identical logs.

>>> from sandbox.world.level import validate_level
>>> level = validate_level({"name": "demo", "start": {"x_m": 0.5, "y_m": 0.5},
...     "trajectory": {"kind": "line", "start_m": [0.5, 0.5]},
...     "timing": {"duration_s": 1.0}})
>>> sim = Simulation(level, backend="kinematic")
>>> obs = sim.reset()
>>> while not sim.done:
...     obs = sim.step(WheelSpeeds(4.0, 4.0))
>>> round(sim.state.pose.x - 0.5, 2)  # 1 s at up to 0.1 m/s, after the wheel lag
0.09
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from sandbox.backends import Backend, RobotState, make_backend
from sandbox.sensing.pose import PoseSensor, SensorReading, TruthSensor
from sandbox.sim.drive import saturate, twist_to_wheels
from sandbox.sim.log import RunLog, reading_columns
from sandbox.world import limits
from sandbox.world.errors import LevelError, SandboxError
from sandbox.world.level import Level
from sandbox.world.trajectories import Trajectory, make_trajectory
from sandbox.world.types import (
    Command,
    Observation,
    Pose,
    TrackingError,
    TwistCommand,
    WheelSpeeds,
)


def check_run(level: Level, seed: int, duration_s: float | None) -> None:
    """Refuse a seed or run length the run cannot take, before anything is built.

    Raises:
        SandboxError: ``seed`` or ``duration_s`` (the ``--seed`` and ``--duration``
            options) is negative, non-finite or too large (``sandbox.world.limits``).
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= limits.MAX_SEED:
        raise SandboxError(f"seed (--seed): expected an integer in 0..2**63-1 (got {seed!r})")
    if duration_s is None:
        return
    if (
        isinstance(duration_s, bool)
        or not isinstance(duration_s, numbers.Real)
        or not (math.isfinite(duration_s) and duration_s > 0)
    ):
        raise SandboxError(
            f"duration_s (--duration): expected a positive finite number [s] (got {duration_s!r})"
        )
    timing = level.timing
    too_large = limits.run_size_problem(duration_s, timing.control_hz, timing.physics_hz)
    if too_large:
        raise SandboxError(f"duration_s (--duration): {duration_s} s is {too_large}")


class CommandError(ValueError):
    """A command is not a finite ``TwistCommand`` or ``WheelSpeeds``."""


@dataclass(frozen=True, slots=True)
class RandomStreams:
    """The independent random generators of one run, spawned from its seed."""

    backend: np.random.Generator
    controller: np.random.Generator
    sensor: np.random.Generator

    @classmethod
    def from_seed(cls, seed: int) -> RandomStreams:
        """Spawn the streams from ``SeedSequence(seed)`` in a fixed order."""
        children = np.random.SeedSequence(seed).spawn(3)
        backend, controller, sensor = (np.random.default_rng(c) for c in children)
        return cls(backend, controller, sensor)


def make_sensor(level: Level, rng: np.random.Generator) -> PoseSensor:
    """The pose sensor the level asks for."""
    if level.sensor.kind == "vision":
        from sandbox.sensing.vision.sensor import VisionSensor  # OpenCV only when it is needed

        return VisionSensor(level, level.sensor.camera, rng)
    return TruthSensor()


def command_to_wheels(command: Command, level: Level) -> WheelSpeeds:
    """A controller's command as saturated wheel speeds [rad/s].

    Values that are not ``float`` (ints, numpy scalars) are converted to ``float`` first;
    a command whose values already are passes through as it is.

    Raises:
        CommandError: the command has the wrong type or a non-finite value.
    """
    if isinstance(command, TwistCommand):
        values: tuple[float, ...] = (command.u, command.v, command.r)
    elif isinstance(command, WheelSpeeds):
        values = (command.left, command.right)
    else:
        raise CommandError(f"expected a TwistCommand or WheelSpeeds, got {type(command).__name__}")
    all_float = True
    for value in values:
        if type(value) is not float:
            all_float = False
            if not isinstance(value, numbers.Real):
                raise CommandError(f"non-finite or non-numeric value in {command!r}")
        if not math.isfinite(value):
            raise CommandError(f"non-finite or non-numeric value in {command!r}")
    if isinstance(command, TwistCommand):
        if not all_float:
            command = TwistCommand(
                float(command.u), float(command.v), float(command.r), command.mapping
            )
        return twist_to_wheels(command, level.robot)
    if not (all_float and type(command) is WheelSpeeds):
        command = WheelSpeeds(float(command.left), float(command.right))
    return saturate(command, level.robot.max_wheel_speed_radps)


class Simulation:
    """A level, a backend, a sensor and a reference, stepped one control period at a time.

    Args:
        level: the validated level.
        backend: a registered backend name (``physics`` or ``kinematic``).
        seed: the run's seed; ``None`` takes the level's.
        duration_s: overrides the level's duration [s].
    """

    def __init__(
        self,
        level: Level,
        *,
        backend: str = "physics",
        seed: int | None = None,
        duration_s: float | None = None,
    ) -> None:
        self.level = level
        self.backend_name = backend
        self.seed = level.seed if seed is None else seed
        timing = level.timing
        duration = timing.duration_s if duration_s is None else duration_s
        check_run(level, self.seed, duration_s)
        try:
            self.trajectory: Trajectory = make_trajectory(level.trajectory)
        except ValueError as exc:  # a degenerate path: coincident waypoints, a cusp
            raise LevelError("<level>", "trajectory", str(exc)) from None
        self.rng = RandomStreams.from_seed(self.seed)
        try:
            with np.errstate(over="raise", invalid="raise", divide="raise"):
                self.backend: Backend = make_backend(backend, level, self.rng.backend)
        except SandboxError:
            raise
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise LevelError(
                "<level>",
                "robot",
                f"the {backend} backend cannot simulate this level: {type(exc).__name__}: {exc}",
            ) from None
        self.sensor: PoseSensor = make_sensor(level, self.rng.sensor)
        self.control_dt = 1.0 / timing.control_hz
        self.substeps = timing.substeps
        self.duration_s = duration
        self.total_steps = max(1, round(duration * timing.control_hz))
        self.log = RunLog(self.total_steps)
        self.reset()

    def reference_outside_arena(self, samples: int = 2000) -> str | None:
        """Where the reference first leaves the arena over the run, or None if it stays in.

        Not an error (a level may aim the reference at a wall on purpose): the runner
        records it in the summary's ``warnings`` and ``skidsteer run`` prints it. The
        reference is sampled at up to ``samples`` control steps spread over the run.
        """
        arena = self.level.arena
        stride = max(1, self.total_steps // samples)
        for k in range(0, self.total_steps + 1, stride):
            ref = self.trajectory.sample(k * self.control_dt)
            if not (0.0 <= ref.x <= arena.width_m and 0.0 <= ref.y <= arena.height_m):
                return (
                    f"the reference leaves the {arena.width_m:g} x {arena.height_m:g} m arena "
                    f"at t = {k * self.control_dt:.2f} s, at ({ref.x:.3f}, {ref.y:.3f}) m"
                )
        return None

    @property
    def step_index(self) -> int:
        """Control steps taken since the reset."""
        return self._k

    @property
    def time(self) -> float:
        """Simulation time [s], k * control period (exact, no accumulated sum)."""
        return self._k * self.control_dt

    @property
    def done(self) -> bool:
        """Whether the run has reached its duration."""
        return self._k >= self.total_steps

    @property
    def state(self) -> RobotState:
        """The robot's true state now."""
        return self.backend.state()

    @property
    def reading(self) -> SensorReading:
        """The sensor reading the controller sees now."""
        return self._reading

    def reset(self) -> Observation:
        """Put the robot at the level's start and return the first observation."""
        start = Pose(*self.level.start_pose_rad)
        self.backend.reset(start)
        self.sensor.reset(start)
        self.log.clear()
        self._k = 0
        return self._observe()

    def _observe(self) -> Observation:
        t = self.time
        state = self.backend.state()
        rocks = self.backend.rock_poses() if getattr(self.sensor, "sees_rocks", True) else []
        reading = self.sensor.measure(state, rocks)
        reference = self.trajectory.sample(t)
        self._state, self._reading, self._reference = state, reading, reference
        self._obs = Observation(
            t, self.control_dt, reading.pose, reference, state.wheels, reading.fresh
        )
        return self._obs

    @property
    def observation(self) -> Observation:
        """The observation for the current control step."""
        return self._obs

    def step(self, command: Command, driver: str = "controller") -> Observation:
        """Log this control step, apply ``command`` for one control period, observe again.

        Args:
            command: the command for this step.
            driver: who issued it (``controller``, or ``keyboard`` in play mode).

        Raises:
            CommandError: the command is not a finite ``TwistCommand``/``WheelSpeeds``;
                nothing is logged or advanced for it.
        """
        if self.done:
            raise RuntimeError("the run is over; call reset()")
        wheels = command_to_wheels(command, self.level)
        self.log_step(wheels, driver)
        self.backend.advance(wheels, self.substeps)
        self._k += 1
        return self._observe()

    def log_step(self, wheels: WheelSpeeds, driver: str = "controller") -> None:
        """Append this control step's row to the log (``COLUMNS``), without advancing.

        Args:
            wheels: the wheel speeds commanded this step [rad/s].
            driver: who issued the command.
        """
        state, ref, reading = self._state, self._reference, self._reading
        pose = state.pose
        err = TrackingError.between(pose, ref, wrap=True)
        self.log.append(
            (
                self.time,
                *pose,  # x, y, theta
                *reading.pose,  # x_est, y_est, theta_est
                float(reading.fresh),
                float(reading.detected),
                ref.x,
                ref.y,
                ref.theta,
                *err,  # e1, e2, e3 (wrapped)
                *wheels,  # wl_cmd, wr_cmd
                *state.wheels,  # wl, wr
                *state.twist,  # u, v, r
                float(self.backend.contacts),
                *reading_columns(reading),
            ),
            driver,
        )
