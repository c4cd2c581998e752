"""The play window: events, a fixed-step accumulator, drawing at the frame rate.

Timing: the window renders at up to ``fps`` frames per second; the simulation advances
in whole control steps (:meth:`Session.step`, one control period of physics steps each)
from an accumulator counted in control steps. Each frame adds ``speed * elapsed *
control_hz`` to it, with ``elapsed`` the real time since the previous frame capped at
``MAX_FRAME_GAP_S``, and runs its whole part. The simulation never waits on drawing, and
after a stall it does not try to catch up more than that cap. The frame clock is a seam
(:mod:`sandbox.play.clock`).

Inputs: key events are tracked as a set of held keys (posted events work too, which
the tests use). Drive keys held override the controller for every step they are held
(``driver`` ``keyboard`` in the log); Space turns the autopilot off (the keyboard then
drives every step, stopped when no key is held) and on again. In a replay the inputs
come from the recording instead and the drive keys do nothing.

A game (``--manual``) starts with a countdown of ``COUNTDOWN_S`` of real time before
the reference starts, may show a ghost robot to race (:mod:`sandbox.play.ghost`), and
when it ends with a score that makes the level's high-score table
(:mod:`sandbox.play.scores`) it asks for the player's name (Enter saves, Esc skips).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import pygame

from sandbox.play import keys as k
from sandbox.play.camera_view import CameraView, has_camera
from sandbox.play.capture import WindowRecorder
from sandbox.play.clock import (
    FPS,
    MAX_FRAME_GAP_S,
    FixedClock,
    FrameClock,
    RealClock,
    next_speed,
)
from sandbox.play.draw import SceneFrame, SceneRenderer
from sandbox.play.game import GameResult, PlayResult
from sandbox.play.ghost import Ghost
from sandbox.play.hud import HELP, HudState
from sandbox.play.painter import WindowContent, WindowPainter
from sandbox.play.scores import HighScores, NameEntry, game_score, level_key
from sandbox.play.session import KEYBOARD, ReplayCursor, Session
from sandbox.play.stepper import COUNTDOWN_S, TRAIL_SECONDS, Stepper
from sandbox.play.window import open_window
from sandbox.world.types import TrackingError, wrap_angle

__all__ = [
    "COUNTDOWN_S",
    "FPS",
    "MAX_FRAME_GAP_S",
    "TRAIL_SECONDS",
    "FixedClock",
    "PlayApp",
    "PlayResult",
    "RealClock",
]

DRIVE_KEYS = k.DRIVE_KEYS

EventScript = Mapping[int, Sequence[Any]] | Callable[[int], Iterable[Any]]
"""Events to post before a frame: by frame number, or a function of it."""


class PlayApp(Stepper):
    """The interactive window around a :class:`~sandbox.play.session.Session`.

    The stepping (inputs, accumulator, countdown) is :class:`~sandbox.play.stepper.Stepper`'s;
    this adds the window: events, drawing, the end of a game, the video.

    Args:
        session: the session to play (or to replay into).
        manual: start with the autopilot off (the ``--manual`` game).
        speed: initial simulation speed relative to real time [-].
        clock: the frame clock (default: :class:`RealClock` at ``FPS``).
        size: initial window size [px] (None: fitted to the display).
        replay: feed the session from a recording instead of the keyboard.
        compare: ranks a finished game against the controllers (None: no ranking).
        title: window title.
        screen: a window already open (None: one is opened).
        headless: open no visible window (SDL's dummy driver).
        countdown_s: real time before the reference starts [s] (None: ``COUNTDOWN_S``
            in a game, none otherwise).
        ghost: a recorded run to race, drawn faintly (None: none).
        scores: the high-score tables a game enters (None: none kept).
        player_name: enter a high score under this name without asking (None: ask).
        video: records what the window shows (None: nothing recorded).
    """

    def __init__(
        self,
        session: Session,
        *,
        manual: bool = False,
        speed: float = 1.0,
        clock: FrameClock | None = None,
        size: tuple[int, int] | None = None,
        replay: ReplayCursor | None = None,
        compare: Callable[[Session, dict[str, Any]], GameResult] | None = None,
        title: str | None = None,
        screen: pygame.Surface | None = None,
        headless: bool = False,
        countdown_s: float | None = None,
        ghost: Ghost | None = None,
        scores: HighScores | None = None,
        player_name: str | None = None,
        video: WindowRecorder | None = None,
    ) -> None:
        self.compare = compare
        if screen is None:
            screen = open_window(
                title or f"skidsteer play - {session.level.name}", size, headless=headless
            )
        elif size is not None and screen.get_size() != size:
            screen = pygame.display.set_mode(size, pygame.RESIZABLE)
        self.screen = screen
        self.clock: FrameClock = clock if clock is not None else RealClock()
        self.ghost = ghost
        self.scores = scores
        self.player_name = player_name
        self.video = video
        self.show_help = False
        self.show_camera = True
        self.paused = False
        self.running = True
        self.frames = 0
        self.fps = 0.0
        self.frame_ms = 0.0
        self._defer_camera = False
        super().__init__(
            session, manual=manual, speed=speed, replay=replay, countdown_s=countdown_s
        )
        self.painter = WindowPainter(session.level, self._reference_path())

    def _new_episode(self) -> None:
        super()._new_episode()
        self.entry: NameEntry | None = None
        self.place: int | None = None

    @property
    def scene(self) -> SceneRenderer:
        """The arena's renderer."""
        return self.painter.scene

    @property
    def camera(self) -> CameraView:
        """The camera inset."""
        return self.painter.camera

    # ----------------------------------------------------------------- frames

    def run(self, max_frames: int | None = None, events_script: EventScript | None = None) -> int:
        """Run frames until Esc, the window closes, or ``max_frames``; return the count.

        Args:
            max_frames: stop after this many frames (None: no limit).
            events_script: events to post before given frames (tests, automation).
        """
        count = 0
        while self.running and (max_frames is None or count < max_frames):
            if events_script is not None:
                if callable(events_script):
                    scripted = list(events_script(count))
                else:
                    scripted = list(events_script.get(count, ()))
                for event in scripted:
                    pygame.event.post(event)
            self.frame()
            count += 1
        return count

    def frame(self, events: Iterable[Any] | None = None) -> None:
        """One frame: wait for it, handle events, advance the simulation, draw."""
        elapsed = self.clock.tick()
        start = time.perf_counter()
        for event in pygame.event.get() if events is None else events:
            self.handle(event)
        captured = getattr(self.session.sim.sensor, "frames_captured", None)
        if self._finish_pending:
            self.finish()
        elif not self.paused:
            self.advance(elapsed)
        # a frame that captured a camera frame (rendering, detection) leaves the inset's
        # conversion to the next one (never two in a row), so the costs do not add up
        fresh = getattr(self.session.sim.sensor, "frames_captured", None) != captured
        self._defer_camera = fresh and not self._defer_camera
        self.draw()
        if self.video is not None:
            self.video.frame(self.screen, elapsed)
        self.frames += 1
        work = time.perf_counter() - start
        self.frame_ms += 0.1 * (1e3 * work - self.frame_ms)
        if elapsed > 0.0:
            self.fps += 0.1 * (1.0 / elapsed - self.fps) if self.fps else 1.0 / elapsed

    def finish(self) -> PlayResult:
        """End the episode: its summary, (for a game) the ranking and the high scores."""
        if self.result is None:
            summary = self.session.summary()
            game = None
            if self.is_game and self.compare is not None and len(self.session.sim.log):
                game = self.compare(self.session, summary)
            self.result = PlayResult(summary, game)
            self._offer_high_score()
        self._finish_pending = False
        return self.result

    # ------------------------------------------------------------ high scores

    @property
    def score_key(self) -> str:
        """The high-score table of this level and backend."""
        return level_key(self.session.level, self.session.sim.backend_name)

    def _offer_high_score(self) -> None:
        if self.scores is None or self.result is None or self.replay is not None:
            return
        if not self.manual:
            return
        share = self.session.autopilot_share if len(self.session.sim.log) else 1.0
        scored = game_score(self.result.summary, share)
        if scored is not None and self.scores.place(self.score_key, scored[0]) is not None:
            if self.player_name is not None:
                self.save_high_score(self.player_name)
                return
            from sandbox.play.scores import default_player_name

            self.entry = NameEntry(default_player_name())
            return
        self.result = replace(self.result, scores=self.scores.lines(self.score_key))

    def save_high_score(self, name: str) -> int | None:
        """Enter the finished game in the table under ``name``; its place (None: not in)."""
        self.entry = None
        if self.scores is None or self.result is None:
            return None
        summary = self.result.summary
        scored = game_score(summary, self.session.autopilot_share)
        if scored is None:
            return None
        self.place = self.scores.add(
            self.score_key,
            self.session.level.name,
            name,
            scored[0],
            scored[1],
            self.session.recording(),
            summary.get("rms_position_error_m"),
        )
        self.result = replace(self.result, scores=self.scores.lines(self.score_key, self.place))
        return self.place

    # ----------------------------------------------------------------- events

    def handle(self, event: Any) -> None:
        """React to one pygame event."""
        kind = event.type
        if kind == pygame.QUIT:
            self.running = False
        elif kind == pygame.KEYDOWN:
            if self.entry is not None:
                self._name_key(event)
            else:
                self._key_down(event)
        elif kind == pygame.KEYUP:
            self.held.discard(event.key)
        elif kind == pygame.WINDOWFOCUSLOST:
            self.held.clear()  # keys released elsewhere would stay "held"

    def _name_key(self, event: Any) -> None:
        assert self.entry is not None
        if event.key in k.ENTER:
            self.save_high_score(self.entry.text)
        elif event.key == pygame.K_ESCAPE:
            self.entry = None
            if self.result is not None and self.scores is not None:
                self.result = replace(self.result, scores=self.scores.lines(self.score_key))
        elif event.key == pygame.K_BACKSPACE:
            self.entry.key("\x08")
        else:
            self.entry.key(getattr(event, "unicode", ""))

    def _key_down(self, event: Any) -> None:
        key = event.key
        text = getattr(event, "unicode", "")
        if key in k.DRIVE_KEYS:
            if self.replay is None:
                self.held.add(key)
        elif key == pygame.K_ESCAPE:
            if self.manual and self.result is None and not self._finish_pending:
                self.finish()  # a game shows its results before quitting
            else:
                self.running = False
        elif key == pygame.K_SPACE:
            if self.replay is None:
                self.autopilot = not self.autopilot
                self.message = ""
        elif key == pygame.K_p:
            self.paused = not self.paused
            self.accumulator = 0.0
        elif key == pygame.K_n:
            if self.paused and self.countdown <= 0.0:
                self.control_step()
                self._check_end()
        elif key == pygame.K_r:
            self.reset()
        elif key in k.FASTER or text == "+":
            self.speed = next_speed(self.speed, +1)
        elif key in k.SLOWER or text == "-":
            self.speed = next_speed(self.speed, -1)
        elif key == pygame.K_TAB:
            if self.replay is None:
                self.session.switch_controller(self.session.next_controller())
                self.message = ""
        elif key == pygame.K_v:
            self.show_camera = not self.show_camera
            self.painter.hud.invalidate()  # clears the camera inset
        elif key == pygame.K_h:
            self.show_help = not self.show_help

    # ---------------------------------------------------------------- drawing

    def draw(self) -> None:
        """Draw what changed (scene, panel, overlay) and put it on the screen."""
        self.screen = pygame.display.get_surface() or self.screen
        sim = self.session.sim
        state = sim.state
        reading = sim.reading
        estimate = None
        if (
            sim.level.sensor.kind != "truth"
            or math.hypot(reading.pose.x - state.pose.x, reading.pose.y - state.pose.y) > 5e-4
        ):
            estimate = reading.pose
        camera = ("on" if self.show_camera else "off") if has_camera(sim.sensor) else "none"
        scene = SceneFrame(
            pose=state.pose,
            reference=sim.observation.reference.pose,
            estimate=estimate,
            rocks=sim.backend.rock_poses(),
            trail=self.trail.points(),
            tread_phase_m=(self.tread_phase[0], self.tread_phase[1]),
            ghost=None if self.ghost is None else self.ghost.pose_at(sim.time),
        )
        self.painter.draw(
            self.screen,
            WindowContent(
                scene=scene,
                hud=self._hud_state(camera),
                overlay=self._overlay(),
                banner=str(math.ceil(self.countdown)) if self.countdown > 0.0 else "",
                camera_sensor=sim.sensor if camera == "on" and not self._defer_camera else None,
            ),
        )

    def _overlay(self) -> tuple[str, list[str]] | None:
        if self.show_help:
            return "keys", list(HELP)
        if self.entry is not None:
            return "a high score!", [
                "type your name, Enter saves it, Esc skips",
                "",
                f"> {self.entry.text}_",
            ]
        if self.result is not None:
            title = "game over" if self.result.game is not None else "run over"
            return title, [*self.result.lines(), "", "R restart   Esc quit"]
        if self._finish_pending:
            comparing = self.is_game and self.compare is not None
            return ("comparing with the controllers..." if comparing else "finishing..."), []
        return None

    def _hud_state(self, camera: str) -> HudState:
        session = self.session
        sim = session.sim
        state = sim.state
        ref = sim.observation.reference
        err = TrackingError.between(state.pose, ref.pose)
        mode = "AUTOPILOT" if self.autopilot else "MANUAL"
        if self.replay is not None:
            mode = "REPLAY"
        cmd = session.last_command
        return HudState(
            level=session.level.name,
            t_s=sim.time,
            duration_s=sim.duration_s,
            position_error_m=math.hypot(err.e1, err.e2),
            heading_error_rad=wrap_angle(err.e3),
            controller=session.controller_name,
            mode=mode,
            override=self.overriding
            or (self.replay is not None and session.last_driver == KEYBOARD),
            driver=session.last_driver,
            wheel_cmd_radps=(cmd.left, cmd.right),
            wheel_radps=(state.wheels.left, state.wheels.right),
            surge_mps=state.twist.u,
            yaw_rate_radps=state.twist.r,
            sim_speed=self.speed,
            paused=self.paused,
            fps=self.fps,
            frame_ms=self.frame_ms,
            backend=sim.backend_name,
            seed=sim.seed,
            keyboard_steps=session.keyboard_steps,
            camera=camera,
            message=self.message,
            countdown=math.ceil(self.countdown),
            ghost="" if self.ghost is None else self.ghost.label,
        )

    def close(self) -> None:
        """Finish the video, if one is recorded, and close the window."""
        if self.video is not None:
            self.video.close()
            self.video = None
        pygame.display.quit()
