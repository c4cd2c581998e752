"""A play session without a window: the simulation, the active controller, the recording.

:class:`Session` steps one control period at a time, driven either by the active
controller (``manual=None``) or by a manual wheel command (the keyboard), and writes
who drove into the log's ``driver`` column. It records every input
(:mod:`sandbox.play.record`), so :func:`replay` can rebuild the same session from a
recording and produce the same log bit for bit. The window (:mod:`sandbox.play.app`)
only decides what to feed it and when; nothing here imports pygame, so a headless
replay needs no display.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from controllers import CONTROLLERS, Controller, controller_params, make_controller
from sandbox.play.record import ControllerSwitch, Input, RecordError, Recording, log_digest
from sandbox.sim.runner import controller_parameters, make_summary
from sandbox.sim.simulation import Simulation, command_to_wheels
from sandbox.world.level import Level
from sandbox.world.types import WheelSpeeds

KEYBOARD = "keyboard"
"""The ``driver`` of a step the keyboard drove."""

CONTROLLER = "controller"
"""The ``driver`` of a step the controller drove."""


@dataclass(frozen=True)
class PlaySetup:
    """What a session is built from (the same for a live session and its replay).

    Attributes:
        level: the validated level.
        controller: the controller active at the start.
        params: parameters for it, on top of the level's (``controller_parameters``).
        backend: ``physics`` or ``kinematic``.
        seed: the run's seed (None: the level's).
        duration_s: the run length (None: the level's) [s].
        level_file: the level's path, for the summary and the recording.
        overrides: the ``--set`` overrides already applied to ``level``.
        manual: played as a game (autopilot off from the start).
        controllers: further controllers Tab cycles through besides the registered ones
            (plug-in specs such as ``path/to/file.py:Class``); ``controller`` is always one.
    """

    level: Level
    controller: str
    params: Mapping[str, Any] = field(default_factory=dict)
    backend: str = "physics"
    seed: int | None = None
    duration_s: float | None = None
    level_file: str | None = None
    overrides: tuple[str, ...] = ()
    manual: bool = False
    controllers: tuple[str, ...] = ()

    @classmethod
    def from_recording(cls, recording: Recording) -> PlaySetup:
        """The setup a recording was made with."""
        return cls(
            level=recording.validated_level(),
            controller=recording.controller,
            params=dict(recording.controller_params),
            backend=recording.backend,
            seed=recording.seed,
            duration_s=recording.duration_s,
            level_file=recording.level_file,
            overrides=tuple(recording.overrides),
            manual=recording.manual,
        )


class Session:
    """One level played: a :class:`~sandbox.sim.simulation.Simulation`, a controller and its inputs.

    Args:
        setup: what to build. The controller name and parameters are checked here
            (``UnknownNameError``/``ParameterError`` for bad ones).
    """

    def __init__(self, setup: PlaySetup) -> None:
        self.setup = setup
        self.level = setup.level
        self._extra_params: dict[str, Mapping[str, Any]] = {setup.controller: setup.params}
        self.controller_name = setup.controller
        self.restart()

    # ----------------------------------------------------------------- lifecycle

    def restart(self, controller: str | None = None) -> None:
        """Start the level again (R): a fresh simulation from the seed, a fresh controller.

        Args:
            controller: the controller to start with (None: the active one stays). The
                recording starts anew with it.
        """
        setup = self.setup
        if controller is not None:
            self.controller_name = controller
        self.sim = Simulation(
            self.level, backend=setup.backend, seed=setup.seed, duration_s=setup.duration_s
        )
        self.controller = self._build(
            self.controller_name, self._extra_params.get(self.controller_name)
        )
        self.start_controller = self.controller_name
        self.start_params = controller_params(self.controller)
        self.inputs: list[Input] = []
        self.last_command = WheelSpeeds(0.0, 0.0)
        self.last_driver: str | None = None
        self.controller_errors: list[str] = []
        self.keyboard_steps = 0
        self._drove: list[str] = []  # controllers that drove a step, in order of first use
        self._wall_start = time.perf_counter()

    def _build(self, name: str, params: Mapping[str, Any] | None) -> Controller:
        merged = controller_parameters(self.level, name, dict(params or {}))
        ctrl = make_controller(name, merged)
        ctrl.reset(self.level.robot, self.sim.rng.controller)
        return ctrl

    def switch_controller(self, name: str, params: Mapping[str, Any] | None = None) -> None:
        """Make ``name`` the active controller from the next step on (Tab).

        Args:
            name: a registered controller.
            params: its parameters on top of the level's (None: those given for it at
                the start, if any).
        """
        given = params if params is not None else self._extra_params.get(name)
        self.controller = self._build(name, given)
        self.controller_name = name
        self.inputs.append(ControllerSwitch(controller=name, params=self.params))

    @property
    def cycle(self) -> list[str]:
        """What Tab cycles through: the registered controllers, then the plug-ins given.

        The registered ones in alphabetical order, then the plug-ins given at the start
        (``controller`` and ``controllers``), in their order.
        """
        names = list(CONTROLLERS)
        for spec in (self.setup.controller, *self.setup.controllers):
            if spec not in names:
                names.append(spec)
        return names

    def next_controller(self) -> str:
        """The controller after the active one in :attr:`cycle` (wrapping)."""
        names = self.cycle
        if self.controller_name not in names:
            return names[0]
        return names[(names.index(self.controller_name) + 1) % len(names)]

    @property
    def params(self) -> dict[str, Any]:
        """The active controller's effective parameters."""
        return controller_params(self.controller)

    @property
    def done(self) -> bool:
        """Whether the level's duration is reached."""
        return self.sim.done

    # ---------------------------------------------------------------------- steps

    def step(self, manual: WheelSpeeds | None) -> bool:
        """One control step, driven by ``manual`` wheel speeds [rad/s] or the controller.

        Args:
            manual: the keyboard's command, or None to ask the active controller.

        Returns:
            True when the step was taken. False when the run is over, or the controller
            raised or returned an invalid command: then nothing was logged or advanced,
            the message is appended to ``controller_errors``, and the caller decides
            what drives instead.
        """
        sim = self.sim
        if sim.done:
            return False
        if manual is not None:
            self.inputs.append((manual.left, manual.right))
            sim.step(manual, driver=KEYBOARD)
            self.last_command = command_to_wheels(manual, self.level)
            self.last_driver = KEYBOARD
            self.keyboard_steps += 1
            return True
        self.inputs.append(None)
        name = self.controller_name
        try:
            command = self.controller.control(sim.observation)
        except Exception as exc:  # a user's controller may raise anything
            self.controller_errors.append(f"{name!r} raised at t = {sim.time:.3f} s: {exc!r}")
            return False
        try:
            sim.step(command, driver=CONTROLLER)
        except ValueError as exc:
            self.controller_errors.append(f"{name!r} at t = {sim.time:.3f} s: {exc}")
            return False
        self.last_command = command_to_wheels(command, self.level)
        self.last_driver = CONTROLLER
        if name not in self._drove:
            self._drove.append(name)
        return True

    # ------------------------------------------------------------------- results

    @property
    def autopilot_share(self) -> float:
        """The fraction of the logged steps a controller drove [-] (0 with no steps)."""
        n = len(self.sim.log)
        return 0.0 if n == 0 else (n - self.keyboard_steps) / n

    @property
    def all_keyboard(self) -> bool:
        """Whether the keyboard drove every logged step (and there is at least one)."""
        return len(self.sim.log) > 0 and self.keyboard_steps == len(self.sim.log)

    def driver_label(self) -> str:
        """Who drove, for the summary's ``controller``: ``keyboard``, ``smc1+keyboard``..."""
        if self.all_keyboard:
            return KEYBOARD
        names = list(self._drove) or [self.controller_name]
        if self.keyboard_steps:
            names.append(KEYBOARD)
        return "+".join(names)

    def summary(self, wall_time_s: float | None = None) -> dict[str, Any]:
        """``summary.json`` for the session so far (``make_summary`` plus a ``play`` table).

        A session that ends before the level's duration gets an ``error`` saying so (like
        an interrupted ``skidsteer run``), so it cannot pass.
        """
        sim = self.sim
        wall = time.perf_counter() - self._wall_start if wall_time_s is None else wall_time_s
        error = None
        if not sim.done:
            error = f"session ended at t = {sim.time:.3f} s of {sim.duration_s:g} s"
        summary = make_summary(
            sim, self.driver_label(), self.params, wall, error, self.setup.level_file
        )
        summary["play"] = {
            "manual": self.setup.manual,
            "keyboard_steps": self.keyboard_steps,
            "controller_steps": len(sim.log) - self.keyboard_steps,
            "controllers": list(self._drove),
            "controller_errors": list(self.controller_errors),
        }
        return summary

    def recording(self) -> Recording:
        """The inputs since the last (re)start, with the log's length and digest."""
        setup = self.setup
        return Recording(
            level_file=setup.level_file,
            level=self.level.model_dump(mode="json"),
            overrides=list(setup.overrides),
            backend=setup.backend,
            seed=self.sim.seed,
            duration_s=self.sim.duration_s,
            controller=self.start_controller,
            controller_params=self.start_params,
            manual=setup.manual,
            inputs=list(self.inputs),
            control_steps=len(self.sim.log),
            log_sha256=log_digest(self.sim.log),
        )


class ReplayCursor:
    """Feeds a recording's inputs to a session, one control-step attempt at a time."""

    def __init__(self, inputs: Sequence[Input]) -> None:
        self.inputs = list(inputs)
        self.position = 0

    @property
    def exhausted(self) -> bool:
        """Whether every input has been fed."""
        return self.position >= len(self.inputs)

    def rewind(self) -> None:
        """Back to the first input (the session must be restarted too)."""
        self.position = 0

    def advance(self, session: Session) -> bool:
        """Apply controller switches up to the next step input, then that step.

        Returns:
            False when no input was left.

        Raises:
            RecordError: a step input came after the end of the run.
        """
        while not self.exhausted:
            item = self.inputs[self.position]
            self.position += 1
            if isinstance(item, ControllerSwitch):
                session.switch_controller(item.controller, item.params)
                continue
            if session.done:
                raise RecordError(f"input {self.position - 1} comes after the run's last step")
            session.step(None if item is None else WheelSpeeds(item[0], item[1]))
            return True
        return False

    def drain(self, session: Session) -> None:
        """Feed every remaining input."""
        while self.advance(session):
            pass


def replay_session(recording: Recording) -> Session:
    """Rebuild a recorded session headless and feed it every input.

    Raises:
        RecordError: the recording is invalid or does not fit its level.
        UnknownNameError, ParameterError: a recorded controller no longer exists or
            rejects its parameters.
    """
    session = Session(PlaySetup.from_recording(recording))
    ReplayCursor(recording.inputs).drain(session)
    return session


def replay_matches(session: Session, recording: Recording) -> bool:
    """Whether a replayed session's log is the recorded one (when a digest was recorded)."""
    if recording.log_sha256 is None:
        return True
    return (
        len(session.sim.log) == recording.control_steps
        and log_digest(session.sim.log) == recording.log_sha256
    )
