"""Interactive play, headless: key events drive, override, record and replay.

Frames run on a fixed clock (1/60 s each, no waiting), so every count here is exact and
no assert depends on wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pygame

from controllers import CONTROLLERS
from sandbox.cli.play import add_play_commands, rank_game
from sandbox.play import app as app_module
from sandbox.play.app import FixedClock, PlayApp
from sandbox.play.hud import hud_lines
from sandbox.play.keyboard import DriveKeys, manual_command
from sandbox.play.record import (
    ControllerSwitch,
    RecordError,
    load_recording,
    log_digest,
)
from sandbox.play.session import (
    PlaySetup,
    ReplayCursor,
    Session,
    replay_matches,
    replay_session,
)
from sandbox.world.level import Level, validate_level
from tests.conftest import BASE_LEVEL, ROOT, merge

FPS = 60


def make_level(**extra: Any) -> Level:
    raw = merge(
        BASE_LEVEL,
        {
            "start": {"x_m": 1.0, "y_m": 1.0, "theta_deg": 0.0},
            "trajectory": {"kind": "line", "start_m": [1.0, 1.0], "heading_deg": 0.0},
            "stones": [
                {"kind": "rock", "x_m": 2.0, "y_m": 2.0, "mass_kg": 0.1},
                {"kind": "bump", "x_m": 0.5, "y_m": 2.0},
            ],
            "timing": {"duration_s": 4.0},
            "controller": {"name": "kanayama"},
        },
    )
    return validate_level(merge(raw, extra))


def make_session(
    level: Level | None = None, backend: str = "kinematic", manual: bool = False
) -> Session:
    level = level or make_level()
    return Session(
        PlaySetup(
            level=level,
            controller=level.controller.name,
            backend=backend,
            seed=3,
            manual=manual,
            level_file="test.toml",
        )
    )


@pytest.fixture(autouse=True)
def own_folders(tmp_path: Path, monkeypatch: Any) -> None:
    """High scores and caches in the test's folder, never the user's."""
    monkeypatch.setenv("SKIDSTEER_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("SKIDSTEER_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture
def apps() -> Iterator[list[PlayApp]]:
    made: list[PlayApp] = []
    yield made
    for app in made:
        app.close()


@pytest.fixture
def new_app(apps: list[PlayApp]) -> Any:
    def build(session: Session | None = None, **kwargs: Any) -> PlayApp:
        kwargs.setdefault("size", (640, 480))
        app = PlayApp(
            session or make_session(manual=kwargs.get("manual", False)),
            clock=FixedClock(1.0 / FPS),
            **kwargs,
        )
        apps.append(app)
        return app

    return build


def down(key: int, text: str = "") -> pygame.event.Event:
    return pygame.event.Event(pygame.KEYDOWN, key=key, mod=0, unicode=text, scancode=0)


def up(key: int) -> pygame.event.Event:
    return pygame.event.Event(pygame.KEYUP, key=key, mod=0)


def steps(app: PlayApp) -> int:
    return app.session.sim.step_index


# ----------------------------------------------------------------------- driving


def test_manual_command_is_a_tank_drive() -> None:
    w = 10.0
    assert manual_command(DriveKeys(forward=True), w) == manual_command(DriveKeys(forward=True), w)
    fwd = manual_command(DriveKeys(forward=True), w)
    assert fwd.left == fwd.right > 0
    back = manual_command(DriveKeys(back=True), w)
    assert back.left == back.right < 0
    left = manual_command(DriveKeys(left=True), w)
    assert left.right > 0 > left.left
    arc = manual_command(DriveKeys(forward=True, right=True, boost=True), w)
    assert arc.left > arc.right > 0 and max(abs(arc.left), abs(arc.right)) <= w


@pytest.mark.parametrize(
    ("key", "dx_sign", "dtheta_sign"),
    [
        (pygame.K_LEFT, 0, +1),
        (pygame.K_a, 0, +1),
        (pygame.K_RIGHT, 0, -1),
        (pygame.K_d, 0, -1),
        (pygame.K_UP, +1, 0),
        (pygame.K_w, +1, 0),
        (pygame.K_DOWN, -1, 0),
        (pygame.K_s, -1, 0),
    ],
)
def test_held_key_moves_the_robot_the_right_way(
    new_app: Any, key: int, dx_sign: int, dtheta_sign: int
) -> None:
    app = new_app()
    start = app.session.sim.state.pose
    app.run(60, {0: [down(key)]})
    pose = app.session.sim.state.pose
    if dtheta_sign:
        assert (pose.theta - start.theta) * dtheta_sign > 0.3  # about 1 s of spinning
    if dx_sign:
        assert (pose.x - start.x) * dx_sign > 0.05


def test_override_is_logged_and_the_autopilot_resumes_on_release(new_app: Any) -> None:
    app = new_app()
    app.run(30)  # autopilot
    n0 = steps(app)
    assert n0 > 0 and set(app.session.sim.log.drivers) == {"controller"}
    assert app.autopilot and not app.overriding

    app.run(60, {0: [down(pygame.K_LEFT)]})
    n1 = steps(app)
    assert app.overriding
    text = " ".join(t for t, _ in hud_lines(app._hud_state("none")))
    assert "KEYBOARD OVERRIDE" in text and "AUTOPILOT" in text
    drivers = app.session.sim.log.drivers
    assert drivers[n0:n1] == ["keyboard"] * (n1 - n0)
    cols = app.session.sim.log.columns()
    assert np.all(cols["wr_cmd"][n0:n1] > 0) and np.all(cols["wl_cmd"][n0:n1] < 0)

    app.run(30, {0: [up(pygame.K_LEFT)]})
    drivers = app.session.sim.log.drivers
    assert steps(app) > n1 and drivers[n1:] == ["controller"] * (steps(app) - n1)
    assert not app.overriding
    assert app.session.keyboard_steps == n1 - n0


def test_space_switches_the_autopilot_off_and_the_robot_stops(new_app: Any) -> None:
    app = new_app()
    app.run(30)
    app.run(60, {0: [down(pygame.K_SPACE), up(pygame.K_SPACE)]})
    assert not app.autopilot
    log = app.session.sim.log
    cols = log.columns()
    manual = [i for i, d in enumerate(log.drivers) if d == "keyboard"]
    assert manual and manual[-1] == len(log) - 1
    assert np.all(cols["wl_cmd"][manual] == 0.0) and np.all(cols["wr_cmd"][manual] == 0.0)
    assert abs(cols["wl"][-1]) < 0.05 and abs(cols["wr"][-1]) < 0.05  # the wheel lag settled
    assert "MANUAL" in [t for t, _ in hud_lines(app._hud_state("none"))]
    n = steps(app)
    app.run(12, {0: [down(pygame.K_SPACE)]})
    assert app.autopilot and set(app.session.sim.log.drivers[n:]) == {"controller"}


def test_sim_runs_at_its_own_rate_and_speed_keys_scale_it(new_app: Any) -> None:
    app = new_app()
    app.run(60)
    assert 49 <= steps(app) <= 50  # 1 s at 50 Hz, whatever the frame rate
    app.run(1, {0: [down(pygame.K_PLUS, "+")]})
    assert app.speed == 2.0
    n = steps(app)
    app.run(60)
    assert 99 <= steps(app) - n <= 101
    app.run(1, {0: [down(pygame.K_MINUS, "-"), down(pygame.K_MINUS, "-")]})
    assert app.speed == 0.5


def test_a_long_stall_is_not_caught_up(new_app: Any) -> None:
    app = new_app()
    taken = app.advance(5.0)  # a 5 s hiccup
    assert taken == round(app_module.MAX_FRAME_GAP_S * 50)


def test_pause_and_single_step_advance_exactly_one_control_step(new_app: Any) -> None:
    app = new_app()
    app.run(20)
    app.run(30, {0: [down(pygame.K_p)]})
    assert app.paused
    n = steps(app)
    app.run(10)
    assert steps(app) == n
    app.run(5, {0: [down(pygame.K_n)]})
    assert steps(app) == n + 1
    app.run(3, {0: [down(pygame.K_n)], 1: [down(pygame.K_n)]})
    assert steps(app) == n + 3
    app.run(1, {0: [down(pygame.K_p)]})
    assert not app.paused


def test_r_resets_the_level(new_app: Any) -> None:
    app = new_app()
    start = app.session.sim.state.pose
    app.run(40, {0: [down(pygame.K_UP)]})
    assert steps(app) > 0 and app.session.sim.state.pose != start
    app.run(1, {0: [up(pygame.K_UP), down(pygame.K_r)]})
    sim = app.session.sim
    assert sim.step_index <= 1  # the frame after the reset may take its first step
    app.run(1, {0: [down(pygame.K_p)]})
    app.run(1, {0: [down(pygame.K_r)]})
    assert app.session.sim.step_index == 0 and len(app.session.sim.log) == 0
    assert app.session.sim.state.pose == start and app.session.inputs == []


def test_tab_cycles_the_registry_and_is_recorded(new_app: Any) -> None:
    app = new_app()
    names = list(CONTROLLERS)
    first = app.session.controller_name
    app.run(len(names), {i: [down(pygame.K_TAB)] for i in range(len(names))})
    assert app.session.controller_name == first  # all the way round
    switches = [i for i in app.session.inputs if isinstance(i, ControllerSwitch)]
    expected = names[names.index(first) + 1 :] + names[: names.index(first) + 1]
    assert [s.controller for s in switches] == expected


def test_window_close_and_escape_quit(new_app: Any) -> None:
    app = new_app()
    assert app.run(100, {3: [pygame.event.Event(pygame.QUIT)]}) == 4
    app = new_app()
    assert app.run(100, {5: [down(pygame.K_ESCAPE)]}) == 6


def test_max_frames_ends_the_session(new_app: Any) -> None:
    app = new_app()
    assert app.run(max_frames=7) == 7
    assert app.frames == 7 and app.running


def test_resize_refits_the_arena_and_keys_toggle_overlays(new_app: Any) -> None:
    app = new_app()
    app.run(1)
    big = app.scene.view.scale
    app.screen = pygame.display.set_mode((400, 300), pygame.RESIZABLE)
    app.run(1, {0: [down(pygame.K_h), down(pygame.K_v)]})
    assert app.scene.view.scale < big
    assert app.show_help and not app.show_camera
    # y is up: a point higher in the arena is higher on the screen
    assert app.scene.view.point(1.0, 2.0)[1] < app.scene.view.point(1.0, 1.0)[1]


def test_a_camera_frame_is_shown_when_the_sensor_has_one(new_app: Any) -> None:
    class Camera:
        """A sensor with a camera: the truth, and a frame per control step."""

        def __init__(self) -> None:
            self.frames_captured = 0

        def reset(self, pose: Any) -> None: ...

        def measure(self, state: Any, rocks: Any) -> Any:
            from sandbox.sensing.pose import SensorReading

            self.frames_captured += 1
            return SensorReading(state.pose)

        @property
        def last_frame(self) -> Any:
            image = np.zeros((48, 64, 3), dtype=np.uint8)
            image[:, :, 2] = 200  # red in BGR
            return image

    app = new_app()
    app.session.sim.sensor = Camera()
    app.run(3)
    assert app._hud_state("on").camera == "on"
    surface = app.camera.frame_surface
    assert surface is not None and surface.get_size() == (64, 48)
    assert tuple(surface.get_at((3, 3)))[:3] == (200, 0, 0)
    app.run(1, {0: [down(pygame.K_v)]})
    assert not app.show_camera


def test_a_failing_controller_hands_over_to_the_keyboard(new_app: Any) -> None:
    class Boom:
        def reset(self, spec: Any, rng: Any) -> None: ...

        def control(self, obs: Any) -> Any:
            raise RuntimeError("boom")

    app = new_app()
    app.session.controller = Boom()  # type: ignore[assignment]
    app.run(30)
    assert not app.autopilot and "boom" in app.message
    assert steps(app) > 0 and set(app.session.sim.log.drivers) == {"keyboard"}


# ------------------------------------------------------------------- the game


def test_manual_game_ends_with_the_ranking(new_app: Any) -> None:
    level = make_level(timing={"duration_s": 1.0})
    app = new_app(make_session(level, manual=True), manual=True, compare=rank_game, countdown_s=0.0)
    assert not app.autopilot
    app.run(70, {0: [down(pygame.K_UP)]})
    assert app.session.done and app.result is not None
    result = app.result
    assert result.summary["controller"] == "keyboard" and result.summary["error"] is None
    assert result.game is not None and result.game.best is not None
    assert {f.name for f in result.game.controllers} == set(CONTROLLERS)
    lines = result.lines()
    assert any(line.startswith("you") for line in lines)
    assert result.game.to_json()["best"] == result.game.best.name
    assert app.running
    app.run(5, {0: [down(pygame.K_ESCAPE)]})
    assert not app.running


def test_escape_in_a_game_shows_results_first(new_app: Any) -> None:
    app = new_app(
        make_session(manual=True),
        manual=True,
        countdown_s=0.0,
        compare=lambda s, summary: rank_game(s, summary),
    )
    app.run(20, {0: [down(pygame.K_LEFT)], 10: [down(pygame.K_ESCAPE)]})
    assert app.running and app.result is not None and app.result.game is not None
    assert app.result.summary["error"]  # it ended before the level's duration
    n = steps(app)
    app.run(5)
    assert steps(app) == n  # frozen on the results
    app.run(2, {0: [down(pygame.K_ESCAPE)]})
    assert not app.running


# ------------------------------------------------------------ record and replay


def drive_a_mixed_session(app: PlayApp) -> None:
    """Autopilot, an override, a controller switch, manual driving, a reset-free mix."""
    script = {
        0: [],
        20: [down(pygame.K_LEFT)],
        45: [up(pygame.K_LEFT), down(pygame.K_TAB)],
        70: [down(pygame.K_SPACE), down(pygame.K_UP)],
        90: [down(pygame.K_RIGHT)],
        110: [up(pygame.K_UP), up(pygame.K_RIGHT), down(pygame.K_SPACE)],
        130: [down(pygame.K_PLUS, "+")],
    }
    app.run(170, script)


@pytest.mark.parametrize("backend", ["kinematic", "physics"])
def test_a_recorded_session_replays_bit_for_bit(new_app: Any, tmp_path: Path, backend: str) -> None:
    app = new_app(make_session(backend=backend))
    drive_a_mixed_session(app)
    session = app.session
    assert {"keyboard", "controller"} <= set(session.sim.log.drivers)
    path = session.recording().save(tmp_path / "rec.json")
    recording = load_recording(path)
    assert recording.level == session.level.model_dump(mode="json")
    assert recording.backend == backend and recording.seed == 3

    replayed = replay_session(recording)
    assert replay_matches(replayed, recording)
    assert log_digest(replayed.sim.log) == log_digest(session.sim.log)
    assert np.array_equal(replayed.sim.log.array(), session.sim.log.array())
    assert replayed.sim.log.drivers == session.sim.log.drivers

    window = new_app(
        Session(PlaySetup.from_recording(recording)), replay=ReplayCursor(recording.inputs)
    )
    window.run(400, {5: [down(pygame.K_LEFT)]})  # drive keys do nothing in a replay
    assert window.result is not None
    assert log_digest(window.session.sim.log) == recording.log_sha256


def test_a_reset_starts_a_new_recording(new_app: Any) -> None:
    app = new_app()
    app.run(30, {0: [down(pygame.K_TAB), down(pygame.K_UP)], 20: [down(pygame.K_r)]})
    recording = app.session.recording()
    assert recording.controller == app.session.controller_name
    assert not any(isinstance(i, ControllerSwitch) for i in recording.inputs)
    assert log_digest(replay_session(recording).sim.log) == recording.log_sha256


def test_a_recording_is_checked(tmp_path: Path) -> None:
    session = make_session()
    session.step(None)
    good = session.recording().model_dump(mode="json")
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({**good, "extra": 1}))
    with pytest.raises(RecordError, match="extra"):
        load_recording(path)
    path.write_text(json.dumps({**good, "inputs": [None] * 1000}))
    with pytest.raises(RecordError, match="after the run's last step"):
        replay_session(load_recording(path))
    path.write_text(json.dumps({**good, "inputs": [[0.0, 1.0]]}))
    assert not replay_matches(replay_session(load_recording(path)), load_recording(path))
    with pytest.raises(RecordError, match="no such recording"):
        load_recording(tmp_path / "missing.json")


# ------------------------------------------------------------------- command line


def play_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="skidsteer")
    add_play_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    code: int = args.func(args)
    return code


def test_play_and_replay_commands_write_the_same_outputs(
    tmp_path: Path, monkeypatch: Any, capsys: Any
) -> None:
    monkeypatch.setattr(app_module, "RealClock", FixedClock)  # no waiting in tests
    level = tmp_path / "lvl.toml"
    level.write_text((ROOT / "levels" / "paper-line.toml").read_text())
    record = tmp_path / "rec.json"
    code = play_main(
        [
            "play",
            str(level),
            "--backend",
            "kinematic",
            "--max-frames",
            "40",
            "--record",
            str(record),
            "--out",
            str(tmp_path / "play"),
            "--set",
            "timing.duration_s=2",
            "--no-plots",
        ]
    )
    # the session ended by --max-frames before the level did: as asked, so exit 0, and
    # the summary says it was truncated
    assert code == 0
    assert json.loads((tmp_path / "play" / "summary.json").read_text())["truncated"] is True
    level.unlink()  # the replay uses the recorded content, not the file
    code = play_main(
        ["replay", str(record), "--headless", "--out", str(tmp_path / "rep"), "--no-plots"]
    )
    assert code == 0  # a replay of that truncated session reproduces it
    play_log = (tmp_path / "play" / "log.csv").read_bytes()
    assert play_log == (tmp_path / "rep" / "log.csv").read_bytes()
    assert play_log.count(b"\n") == 1 + 40 * 50 // 60
    code = play_main(
        ["replay", str(record), "--out", str(tmp_path / "win"), "--no-plots", "--max-frames", "3"]
    )  # the rest replays headless
    assert (tmp_path / "win" / "log.csv").read_bytes() == play_log
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert summary["play"]["controller_steps"] == summary["control_steps"]
    assert "recorded ->" in capsys.readouterr().out


def test_a_whole_manual_game_from_the_command_line(
    tmp_path: Path, monkeypatch: Any, capsys: Any
) -> None:
    monkeypatch.setattr(app_module, "RealClock", FixedClock)
    code = play_main(
        [
            "play",
            "paper-line",
            "--backend",
            "kinematic",
            "--manual",
            "--set",
            "timing.duration_s=1",
            "--max-frames",
            str(3 * 60 + 80),
            "--out",
            str(tmp_path),
            "--no-plots",
            "--name",
            "ann",
        ]
    )
    assert code in (0, 1)  # 3 s of countdown, then 1 s of driving and the results
    game = json.loads((tmp_path / "game.json").read_text())
    assert game["best"] in CONTROLLERS and game["player"]["name"] == "you"
    assert game["ranked"] and game["autopilot_share"] == 0.0
    out = capsys.readouterr().out
    assert "you" in out and "high scores" in out and " 1. ann" in out
    scores = json.loads((tmp_path / "data" / "highscores.json").read_text())
    (table,) = scores["tables"].values()
    assert table["entries"][0]["name"] == "ann"
    assert (tmp_path / "data" / table["entries"][0]["recording"]).is_file()


def test_headless_replay_needs_no_pygame(tmp_path: Path) -> None:
    session = make_session()
    for _ in range(10):
        session.step(None)
    path = session.recording().save(tmp_path / "rec.json")
    code = f"""
import sys
sys.modules["pygame"] = None
from pathlib import Path
import sandbox.play, sandbox.cli.play
from sandbox.play.record import load_recording
from sandbox.play.session import replay_session, replay_matches
rec = load_recording(Path({str(path)!r}))
print(replay_matches(replay_session(rec), rec))
"""
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "True"


def test_drawing_only_what_moves_matches_a_full_redraw(new_app: Any) -> None:
    app = new_app()
    app.run(
        90,
        {
            0: [down(pygame.K_UP), down(pygame.K_LEFT)],
            30: [down(pygame.K_h)],
            50: [down(pygame.K_h)],
            60: [up(pygame.K_LEFT), down(pygame.K_PLUS, "+")],
        },
    )
    rect = app.scene.rect
    incremental = pygame.surfarray.array3d(app.screen.subsurface(rect)).copy()
    app.scene.invalidate()
    app.draw()
    full = pygame.surfarray.array3d(app.screen.subsurface(rect))
    assert np.array_equal(incremental, full)


def test_docstring_examples() -> None:
    import doctest

    from sandbox.play import app as app_mod
    from sandbox.play import (
        camera_view,
        clock,
        draw,
        game,
        ghost,
        hud,
        keyboard,
        record,
        scores,
        session,
        view,
        window,
    )

    for module in (
        app_mod,
        draw,
        game,
        hud,
        keyboard,
        record,
        session,
        camera_view,
        clock,
        ghost,
        scores,
        view,
        window,
    ):
        failed, _ = doctest.testmod(module)
        assert failed == 0, module.__name__
