"""The play window: events, a fixed-step accumulator, drawing at the frame rate.

Timing: the window renders at up to ``fps`` frames per second; the simulation advances
in whole control steps (:meth:`Session.step`, one control period of physics steps each)
from an accumulator counted in control steps. Each frame adds ``speed * elapsed *
control_hz`` to it, with ``elapsed`` the real time since the previous frame capped at
``MAX_FRAME_GAP_S``, and runs its whole part. The simulation never waits on drawing, and
after a stall it does not try to catch up more than that cap. The frame clock is a
seam: :class:`RealClock` waits for the next frame, :class:`FixedClock` returns a fixed
interval at once (tests and benchmarks).

Inputs: key events are tracked as a set of held keys (posted events work too, which
the tests use). Drive keys held override the controller for every step they are held
(``driver`` ``keyboard`` in the log); Space turns the autopilot off (the keyboard then
drives every step, stopped when no key is held) and on again. In a replay the inputs
come from the recording instead and the drive keys do nothing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import pygame

from sandbox.play.draw import CameraView, SceneFrame, SceneRenderer, Trail
from sandbox.play.game import GameResult
from sandbox.play.hud import HELP, Hud, HudState, hud_lines
from sandbox.play.keyboard import DriveKeys, manual_command
from sandbox.play.session import KEYBOARD, ReplayCursor, Session
from sandbox.world.errors import SandboxError
from sandbox.world.trajectories import sample_path
from sandbox.world.types import TrackingError, WheelSpeeds, wrap_angle

FPS = 60
"""Target frame rate [1/s]."""

MAX_FRAME_GAP_S = 0.1
"""Real time a frame may account for at most [s]; longer stalls are not caught up."""

SPEEDS = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
"""Simulation speeds that +/- step through [-]."""

PANEL_WIDTH_PX = 300
"""Width of the side panel [px] (less in a narrow window)."""

TRAIL_SECONDS = 12.0
"""How much of the path the fading trail keeps [s]."""

_FORWARD = {pygame.K_UP, pygame.K_w}
_BACK = {pygame.K_DOWN, pygame.K_s}
_LEFT = {pygame.K_LEFT, pygame.K_a}
_RIGHT = {pygame.K_RIGHT, pygame.K_d}
_BOOST = {pygame.K_LSHIFT, pygame.K_RSHIFT}
DRIVE_KEYS = _FORWARD | _BACK | _LEFT | _RIGHT | _BOOST
"""Key codes that drive (arrows, WASD, Shift)."""

_FASTER = {pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS}
_SLOWER = {pygame.K_MINUS, pygame.K_KP_MINUS, pygame.K_UNDERSCORE}

EventScript = Mapping[int, Sequence[Any]] | Callable[[int], Iterable[Any]]
"""Events to post before a frame: by frame number, or a function of it."""


class FrameClock(Protocol):
    """Paces frames and reports the real time between them."""

    def tick(self) -> float:
        """Wait for the next frame; the time since the previous tick [s] (0 the first time)."""
        ...


class RealClock:
    """Waits with pygame's clock to cap the frame rate; measures with ``perf_counter``."""

    def __init__(self, fps: int = FPS) -> None:
        self.fps = fps
        self._clock = pygame.time.Clock()
        self._last: float | None = None

    def tick(self) -> float:
        """Wait for the next frame; the real time since the previous tick [s]."""
        self._clock.tick(self.fps)
        now = time.perf_counter()
        elapsed = 0.0 if self._last is None else now - self._last
        self._last = now
        return elapsed


class FixedClock:
    """Never waits: every frame is ``dt`` seconds after the previous one (tests, benchmarks)."""

    def __init__(self, dt: float = 1.0 / FPS) -> None:
        self.dt = dt

    def tick(self) -> float:
        """The fixed frame interval [s]."""
        return self.dt


@dataclass(frozen=True)
class PlayResult:
    """How a session ended: its summary, and the game's ranking when it was a game."""

    summary: dict[str, Any]
    game: GameResult | None = None

    def lines(self) -> list[str]:
        """The results, as text lines (for the window and the terminal)."""
        s = self.summary

        def cm(key: str) -> str:
            value = s.get(key)
            return "n/a" if value is None else f"{100.0 * value:.2f} cm"

        lines = [
            f"{s['controller']} on {s['level']}: simulated {s['simulated_s']:.2f} s",
            f"max error after settle {cm('max_position_error_after_settle_m')}   "
            f"rms {cm('rms_position_error_m')}   final {cm('final_position_error_m')}",
            "PASSED" if s["passed"] else "FAILED" + (f" ({s['error']})" if s["error"] else ""),
        ]
        if self.game is not None:
            lines += ["", *self.game.table()]
        return lines


def open_window(size: tuple[int, int], title: str) -> pygame.Surface:
    """Initialise pygame's display and fonts and open a resizable window.

    Raises:
        SandboxError: no display can be opened (set SDL_VIDEODRIVER=dummy to run headless).
    """
    try:
        pygame.display.init()
        pygame.font.init()
        screen = pygame.display.set_mode(size, pygame.RESIZABLE)
    except pygame.error as exc:
        raise SandboxError(
            f"cannot open a window: {exc} (try --headless, or SDL_VIDEODRIVER=dummy)"
        ) from None
    pygame.display.set_caption(title)
    return screen


class PlayApp:
    """The interactive window around a :class:`~sandbox.play.session.Session`.

    Args:
        session: the session to play (or to replay into).
        manual: start with the autopilot off (the ``--manual`` game).
        speed: initial simulation speed relative to real time [-].
        clock: the frame clock (default: :class:`RealClock` at ``FPS``).
        size: initial window size [px].
        replay: feed the session from a recording instead of the keyboard.
        compare: ranks a finished game against the controllers (None: no ranking).
        title: window title.
    """

    def __init__(
        self,
        session: Session,
        *,
        manual: bool = False,
        speed: float = 1.0,
        clock: FrameClock | None = None,
        size: tuple[int, int] = (1200, 800),
        replay: ReplayCursor | None = None,
        compare: Callable[[Session, dict[str, Any]], GameResult] | None = None,
        title: str | None = None,
    ) -> None:
        self.session = session
        self.manual = manual
        self.replay = replay
        self.compare = compare
        self.screen = open_window(size, title or f"skidsteer play - {session.level.name}")
        self.clock: FrameClock = clock if clock is not None else RealClock()
        self.speed = speed
        self.hud = Hud()
        self.camera = CameraView()
        self.show_help = False
        self.show_camera = True
        self.paused = False
        self.running = True
        self.frames = 0
        self.fps = 0.0
        self.frame_ms = 0.0
        self.held: set[int] = set()
        self.message = ""
        self._path = self._reference_path()
        self.scene = SceneRenderer(session.level, self._path)
        self._new_episode()

    # --------------------------------------------------------------- episodes

    def _reference_path(self) -> Any:
        sim = self.session.sim
        n = max(2, min(2000, int(sim.duration_s * 20.0)))
        return sample_path(sim.trajectory, sim.duration_s, n)

    def _new_episode(self) -> None:
        sim = self.session.sim
        self.autopilot = not self.manual
        self.accumulator = 0.0  # [control steps]
        self.result: PlayResult | None = None
        self._finish_pending = False
        capacity = max(2, int(TRAIL_SECONDS * sim.level.timing.control_hz))
        self.trail = Trail(capacity)
        pose = sim.state.pose
        self.trail.append(pose.x, pose.y)
        self.tread_phase = [0.0, 0.0]

    def reset(self) -> None:
        """Start the level again (R); in a replay, rewind it."""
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
        held = self.held
        return DriveKeys(
            forward=bool(held & _FORWARD), back=bool(held & _BACK), left=bool(held & _LEFT),
            right=bool(held & _RIGHT), boost=bool(held & _BOOST),
        )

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

    # ----------------------------------------------------------------- frames

    def run(self, max_frames: int | None = None, events_script: EventScript | None = None
            ) -> int:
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
        if self._finish_pending:
            self.finish()
        elif not self.paused:
            self.advance(elapsed)
        self.draw()
        self.frames += 1
        work = time.perf_counter() - start
        self.frame_ms += 0.1 * (1e3 * work - self.frame_ms)
        if elapsed > 0.0:
            self.fps += 0.1 * (1.0 / elapsed - self.fps) if self.fps else 1.0 / elapsed

    def advance(self, elapsed_s: float) -> int:
        """Add ``elapsed_s`` of real time to the accumulator; run its whole control steps.

        Returns:
            The control steps taken.
        """
        if self.stepping_over:
            self.accumulator = 0.0
            self._check_end()
            return 0
        hz = self.session.level.timing.control_hz
        self.accumulator += min(max(elapsed_s, 0.0), MAX_FRAME_GAP_S) * self.speed * hz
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

    def finish(self) -> PlayResult:
        """End the episode: its summary and (for a game) the ranking; shown in the window."""
        if self.result is None:
            summary = self.session.summary()
            game = None
            if self.is_game and self.compare is not None and len(self.session.sim.log):
                game = self.compare(self.session, summary)
            self.result = PlayResult(summary, game)
        self._finish_pending = False
        return self.result

    # ----------------------------------------------------------------- events

    def handle(self, event: Any) -> None:
        """React to one pygame event."""
        kind = event.type
        if kind == pygame.QUIT:
            self.running = False
        elif kind == pygame.KEYDOWN:
            self._key_down(event)
        elif kind == pygame.KEYUP:
            self.held.discard(event.key)
        elif kind == pygame.WINDOWFOCUSLOST:
            self.held.clear()  # keys released elsewhere would stay "held"

    def _key_down(self, event: Any) -> None:
        key = event.key
        text = getattr(event, "unicode", "")
        if key in DRIVE_KEYS:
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
            if self.paused:
                self.control_step()
                self._check_end()
        elif key == pygame.K_r:
            self.reset()
        elif key in _FASTER or text == "+":
            self.speed = _next_speed(self.speed, +1)
        elif key in _SLOWER or text == "-":
            self.speed = _next_speed(self.speed, -1)
        elif key == pygame.K_TAB:
            if self.replay is None:
                self.session.switch_controller(self.session.next_controller())
                self.message = ""
        elif key == pygame.K_v:
            self.show_camera = not self.show_camera
            self.hud.invalidate()  # clears the camera inset
        elif key == pygame.K_h:
            self.show_help = not self.show_help

    # ---------------------------------------------------------------- drawing

    def draw(self) -> None:
        """Draw what changed (scene, panel, overlay) and put it on the screen."""
        screen = self.screen
        width, height = screen.get_size()
        panel_w = min(PANEL_WIDTH_PX, max(160, width // 3))
        scene_rect = (0, 0, max(1, width - panel_w), height)
        full = self.scene.layout(scene_rect)
        if full:
            self.hud.invalidate()
        sim = self.session.sim
        state = sim.state
        reading = sim.reading
        estimate = None
        if (sim.level.sensor.kind != "truth"
                or math.hypot(reading.pose.x - state.pose.x, reading.pose.y - state.pose.y) > 5e-4):
            estimate = reading.pose
        dirty = self.scene.draw(screen, SceneFrame(
            pose=state.pose,
            reference=sim.observation.reference.pose,
            estimate=estimate,
            rocks=sim.backend.rock_poses(),
            trail=self.trail.points(),
            tread_phase_m=(self.tread_phase[0], self.tread_phase[1]),
        ))
        panel = pygame.Rect(width - panel_w, 0, panel_w, height)
        has_camera = hasattr(sim.sensor, "last_frame")
        camera = ("on" if self.show_camera else "off") if has_camera else "none"
        changed = self.hud.draw_panel(screen, panel, hud_lines(self._hud_state(camera)))
        dirty += changed
        if camera == "on":
            bottom = self.hud.bottom
            inset = pygame.Rect(panel.left + 10, bottom + 8, panel_w - 20,
                                max(10, height - bottom - 18))
            drawn = self.camera.draw(screen, inset, sim.sensor, force=panel in changed)
            if drawn is not None:
                dirty.append(drawn)
        overlay = self._overlay()
        if overlay is not None:
            covered = self.hud.draw_overlay(screen, pygame.Rect(scene_rect), *overlay)
            self.scene.covered(covered)
            dirty.append(covered)
        if full:
            pygame.display.flip()
        else:
            pygame.display.update(dirty)

    def _overlay(self) -> tuple[str, list[str]] | None:
        if self.show_help:
            return "keys", list(HELP)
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
            override=self.overriding or (self.replay is not None
                                         and session.last_driver == KEYBOARD),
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
        )

    def close(self) -> None:
        """Close the window."""
        pygame.display.quit()


def _next_speed(speed: float, direction: int) -> float:
    """The next speed in ``SPEEDS`` up (+1) or down (-1) from ``speed``.

    >>> _next_speed(1.0, +1), _next_speed(1.0, -1), _next_speed(16.0, +1)
    (2.0, 0.5, 16.0)
    """
    if direction > 0:
        faster = [s for s in SPEEDS if s > speed + 1e-12]
        return faster[0] if faster else SPEEDS[-1]
    slower = [s for s in SPEEDS if s < speed - 1e-12]
    return slower[-1] if slower else SPEEDS[0]
