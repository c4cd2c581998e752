"""The simulation side of the play window: inputs, the fixed-step accumulator, the countdown.

:class:`Stepper` turns real time into whole control steps: each call of :meth:`advance`
adds ``speed * elapsed * control_hz`` to an accumulator counted in control steps, with
``elapsed`` capped at ``MAX_FRAME_GAP_S``, and runs its whole part, so the simulation
keeps its fixed step however long a frame takes to draw, and a stall is not caught up
beyond the cap. A game first counts down ``COUNTDOWN_S`` of real time, taking no step.
Each step is driven by the held drive keys, the autopilot (the active controller) or a
recording (a replay). The window (:class:`~sandbox.play.app.PlayApp`) is a Stepper that
also handles events and draws.
"""

from __future__ import annotations

from typing import Any

from sandbox.play import keys as k
from sandbox.play.clock import MAX_FRAME_GAP_S
from sandbox.play.game import PlayResult
from sandbox.play.keyboard import DriveKeys, manual_command
from sandbox.play.session import ReplayCursor, Session
from sandbox.play.view import Trail
from sandbox.world.trajectories import sample_path
from sandbox.world.types import WheelSpeeds

TRAIL_SECONDS = 12.0
"""How much of the path the fading trail keeps [s]."""

COUNTDOWN_S = 3.0
"""Real time a game counts down before the reference starts [s]."""


class Stepper:
    """Steps a session from real time and the inputs.

    Args:
        session: the session to play (or to replay into).
        manual: start with the autopilot off (the ``--manual`` game).
        speed: simulation speed relative to real time [-].
        replay: feed the session from a recording instead of the keyboard.
        countdown_s: real time before the reference starts [s] (None: ``COUNTDOWN_S``
            in a game, none otherwise).
    """

    def __init__(
        self,
        session: Session,
        *,
        manual: bool = False,
        speed: float = 1.0,
        replay: ReplayCursor | None = None,
        countdown_s: float | None = None,
    ) -> None:
        self.session = session
        self.manual = manual
        self.replay = replay
        self.speed = speed
        if countdown_s is None:
            countdown_s = COUNTDOWN_S if manual and replay is None else 0.0
        self.countdown_s = countdown_s
        self.held: set[int] = set()
        self.message = ""
        self._new_episode()

    # --------------------------------------------------------------- episodes

    def _reference_path(self) -> Any:
        sim = self.session.sim
        n = max(2, min(2000, int(sim.duration_s * 20.0)))
        return sample_path(sim.trajectory, sim.duration_s, n)

    def _new_episode(self) -> None:
        """Start an episode's state: autopilot, accumulator, countdown, trail."""
        sim = self.session.sim
        self.autopilot = not self.manual
        self.accumulator = 0.0  # [control steps]
        self.countdown = self.countdown_s  # [s] of real time left before the start
        self.result: PlayResult | None = None
        self._finish_pending = False
        capacity = max(2, int(TRAIL_SECONDS * sim.level.timing.control_hz))
        self.trail = Trail(capacity)
        pose = sim.state.pose
        self.trail.append(pose.x, pose.y)
        self.tread_phase = [0.0, 0.0]

    def reset(self) -> None:
        """Start the level again (R) with the active controller; in a replay, rewind it."""
        if self.replay is not None:
            self.replay.rewind()
            self.session.restart(self.session.setup.controller)
        else:
            self.session.restart()
        self.message = ""
        self._new_episode()

    @property
    def drive_keys(self) -> DriveKeys:
        """The drive keys held now."""
        return k.drive_keys(self.held)

    @property
    def overriding(self) -> bool:
        """Whether held drive keys override the autopilot now."""
        return self.replay is None and self.autopilot and self.drive_keys.driving

    @property
    def stepping_over(self) -> bool:
        """Whether no more steps can be taken in this episode."""
        if self.result is not None or self.session.done:
            return True
        return self.replay is not None and self.replay.exhausted

    def advance(self, elapsed_s: float) -> int:
        """Add ``elapsed_s`` of real time to the accumulator; run its whole control steps.

        During the countdown the time counts it down instead and no step is taken.

        Returns:
            The control steps taken.
        """
        elapsed_s = min(max(elapsed_s, 0.0), MAX_FRAME_GAP_S)
        if self.countdown > 0.0:
            left = self.countdown - elapsed_s
            self.countdown = left if left > 1e-9 else 0.0  # frame times sum inexactly
            return 0
        if self.stepping_over:
            self.accumulator = 0.0
            self._check_end()
            return 0
        self.accumulator += elapsed_s * self.speed * self.session.level.timing.control_hz
        steps = int(self.accumulator)
        self.accumulator -= steps
        taken = 0
        for _ in range(steps):
            if not self.control_step():
                break
            taken += 1
        self._check_end()
        return taken

    def control_step(self) -> bool:
        """Take one control step with the current inputs; False when none can be taken."""
        if self.stepping_over:
            return False
        session = self.session
        if self.replay is not None:
            if not self.replay.advance(session):
                return False
        else:
            keys = self.drive_keys
            spec = session.level.robot
            manual: WheelSpeeds | None = None
            if keys.driving or not self.autopilot:
                manual = manual_command(keys, spec.max_wheel_speed_radps)
            if not session.step(manual):
                if session.done:
                    return False
                self.autopilot = False  # the controller failed: the keyboard takes over
                self.message = "autopilot off: " + session.controller_errors[-1]
                session.step(manual_command(keys, spec.max_wheel_speed_radps))
        self._after_step()
        return True

    def _after_step(self) -> None:
        state = self.session.sim.state
        self.trail.append(state.pose.x, state.pose.y)
        dt = self.session.sim.control_dt
        radius = self.session.level.robot.wheel_radius_m
        self.tread_phase[0] += state.wheels.left * radius * dt
        self.tread_phase[1] += state.wheels.right * radius * dt

    def _check_end(self) -> None:
        if self.result is None and not self._finish_pending and self.stepping_over:
            self._finish_pending = True  # drawn once with a notice, finished next frame

    @property
    def is_game(self) -> bool:
        """Whether this is a game: ``--manual``, or the keyboard drove every step."""
        return self.manual or self.session.all_keyboard
