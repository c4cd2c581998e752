"""The play window as a game: countdown, fair ranking, high scores, ghosts, the window itself.

Frames run on a fixed clock (1/60 s each), so every count is exact and nothing depends on
wall time. High scores and caches go to the test's own folder.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pygame

from controllers import CONTROLLERS
from sandbox.cli.play import rank_game
from sandbox.play import app as app_module
from sandbox.play.capture import WindowRecorder
from sandbox.play.ghost import Ghost, ghost_from_recording, load_ghost
from sandbox.play.hud import hud_lines
from sandbox.play.record import ControllerSwitch, RecordError
from sandbox.play.scores import HighScores, level_key
from sandbox.play.session import replay_session
from sandbox.play.window import window_size
from tests.conftest import ROOT
from tests.test_play import apps, down, make_level, make_session, new_app, play_main, steps, up

__all__ = ["apps", "new_app"]  # fixtures shared with the window's other tests

PLUGIN = "examples/my_controller.py:MyController"


@pytest.fixture(autouse=True)
def own_folders(tmp_path: Path, monkeypatch: Any) -> None:
    monkeypatch.setenv("SKIDSTEER_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("SKIDSTEER_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.chdir(ROOT)  # the plug-in path is relative to the repository


# ------------------------------------------------------------------ countdown


def test_a_game_counts_down_three_seconds_before_the_reference_starts(new_app: Any) -> None:
    app = new_app(make_session(manual=True), manual=True)
    app.run(1)
    assert app._hud_state("none").countdown == 3
    app.run(60, {0: [down(pygame.K_UP)]})  # keys held during the countdown do nothing
    assert steps(app) == 0 and app.session.sim.time == 0.0
    assert app._hud_state("none").countdown == 2
    app.run(119)  # 180 frames = 3 s of real time in all
    assert steps(app) == 0 and app.countdown == 0.0
    app.run(6)  # then 50 Hz: 5 steps in 6 frames, driven by the held key
    assert steps(app) == 5 and app.session.keyboard_steps == 5


def test_no_countdown_with_the_autopilot_or_in_a_replay(new_app: Any) -> None:
    app = new_app()
    app.run(6)
    assert steps(app) == 5


# ------------------------------------------------------------------ fair ranking


def test_a_game_the_autopilot_helped_is_ranked_apart(new_app: Any) -> None:
    level = make_level(timing={"duration_s": 1.0})
    app = new_app(make_session(level, manual=True), manual=True, countdown_s=0.0, compare=rank_game)
    app.run(80, {0: [down(pygame.K_SPACE)]})  # Space: the autopilot drives every step
    assert app.result is not None and app.result.game is not None
    game = app.result.game
    assert app.session.keyboard_steps == 0
    assert game.autopilot_share == 1.0 and not game.ranked and not game.player_won
    assert game.player.name == "you+autopilot"
    table = "\n".join(game.table())
    assert "not ranked as yours: the autopilot drove 100% of the steps" in table
    assert "you beat" not in table


def test_a_game_driven_alone_is_ranked(new_app: Any) -> None:
    level = make_level(timing={"duration_s": 1.0})
    app = new_app(make_session(level, manual=True), manual=True, countdown_s=0.0, compare=rank_game)
    app.run(80, {0: [down(pygame.K_UP)]})
    assert app.result is not None and app.result.game is not None
    assert app.result.game.ranked and app.result.game.player.name == "you"


# ------------------------------------------------------------------ high scores


def finish_game(new_app: Any, scores: HighScores, key: int = pygame.K_UP, **kwargs: Any) -> Any:
    level = make_level(timing={"duration_s": 1.0})
    app = new_app(
        make_session(level, manual=True), manual=True, countdown_s=0.0, scores=scores, **kwargs
    )
    app.run(62, {0: [down(key)]})  # 50 steps in 60 frames, the results at the 62nd
    return app


def test_a_high_score_asks_for_a_name_and_keeps_the_recording(new_app: Any, tmp_path: Path) -> None:
    scores = HighScores(tmp_path / "hs")
    app = finish_game(new_app, scores)
    assert app.result is not None and app.entry is not None  # made the (empty) table
    typed = [down(pygame.K_BACKSPACE)] * 20 + [
        down(pygame.K_z, "Z"),
        down(pygame.K_o, "o"),
        down(pygame.K_r, "r"),  # R: no reset
        down(pygame.K_RETURN),
    ]
    app.run(2, {0: typed})
    assert app.entry is None and app.place == 1 and steps(app) == 50
    key = level_key(app.session.level, "kinematic")
    (entry,) = HighScores(tmp_path / "hs").table(key)
    assert entry.name == "Zor"
    assert entry.score_m == app.result.summary[entry.ranked_by]  # too short to settle: max
    assert "> 1. Zor" in "\n".join(app.result.lines())
    best = scores.best_recording(key)
    assert best is not None
    replayed = replay_session(json_recording(best[1]))
    assert replayed.sim.log.array().tobytes() == app.session.sim.log.array().tobytes()


def json_recording(path: Path) -> Any:
    from sandbox.play.record import load_recording

    return load_recording(path)


def test_tables_are_kept_best_first_and_worse_runs_do_not_enter(
    new_app: Any, tmp_path: Path
) -> None:
    scores = HighScores(tmp_path / "hs")
    for name in ("a", "b"):
        app = finish_game(new_app, scores, player_name=name)
        assert app.place is not None
    forward = [e.score_m for e in scores.table(app.score_key)]
    assert forward[0] == forward[1]  # the same inputs score the same; the first stays first
    assert [e.name for e in scores.table(app.score_key)] == ["a", "b"]
    app = finish_game(new_app, scores, key=pygame.K_LEFT, player_name="c")  # turning: worse
    entries = scores.table(app.score_key)
    assert [e.name for e in entries] == ["a", "b", "c"] and entries[2].score_m > forward[0]


def test_escape_skips_the_name_and_saves_nothing(new_app: Any, tmp_path: Path) -> None:
    scores = HighScores(tmp_path / "hs")
    app = finish_game(new_app, scores)
    app.run(1, {0: [down(pygame.K_ESCAPE)]})
    assert app.entry is None and app.running
    assert scores.table(app.score_key) == []
    assert not (tmp_path / "hs" / "highscores.json").exists()


def test_an_invalid_high_score_file_is_one_clear_error(tmp_path: Path) -> None:
    (tmp_path / "highscores.json").write_text('{"format": "skidsteer-highscores", "x": 1}')
    with pytest.raises(Exception, match=r"highscores.json: x: Extra inputs"):
        HighScores(tmp_path)


# ------------------------------------------------------------------ ghosts


def test_the_ghost_follows_its_recording_in_time(new_app: Any, tmp_path: Path) -> None:
    session = make_session()
    for _ in range(30):
        session.step(None)
    ghost = ghost_from_recording(session.recording(), "me")
    log = session.sim.log.columns()
    assert ghost.pose_at(0.0).x == session.level.start_pose_rad[0]
    assert ghost.pose_at(float(log["t"][9])).x == log["x"][9]
    assert ghost.pose_at(float(log["t"][9]) + 0.01).x == log["x"][9]  # held between steps
    app = new_app(ghost=ghost)
    app.run(13)  # 10 control steps at 50 Hz in 12 frames: the same as the ghost's first 10
    assert ghost.pose_at(app.session.sim.time).x == app.session.sim.state.pose.x
    assert any("ghost" in line and "me" in line for line, _ in hud_lines(app._hud_state("none")))


def test_a_ghost_is_drawn_faintly_where_its_robot_is(new_app: Any) -> None:
    pose = (1.6, 1.0, 0.0)
    ghost = Ghost("g", np.array([0.0]), np.array([pose]))
    with_ghost = new_app(ghost=ghost)
    with_ghost.run(1)
    x, y = (round(c) for c in with_ghost.scene.view.point(pose[0], pose[1]))
    pixel = tuple(with_ghost.screen.get_at((x, y)))[:3]
    floor = (236, 233, 224)
    assert pixel != floor and min(pixel) > 120  # tinted, but pale: a ghost, not the robot


def test_a_ghost_of_another_level_is_refused(tmp_path: Path) -> None:
    session = make_session()
    session.step(None)
    path = session.recording().save(tmp_path / "r.json")
    other = make_level(name="elsewhere")
    with pytest.raises(RecordError, match="recorded on level"):
        load_ghost(path, other)


# ------------------------------------------------------------------ controllers


def test_tab_cycles_the_registry_and_the_plugins_given(new_app: Any) -> None:
    level = make_level()
    from sandbox.play.session import PlaySetup, Session

    session = Session(PlaySetup(level=level, controller=PLUGIN, backend="kinematic"))
    app = new_app(session)
    names = list(CONTROLLERS)
    app.run(len(names) + 1, {i: [down(pygame.K_TAB)] for i in range(len(names) + 1)})
    switches = [i.controller for i in session.inputs if isinstance(i, ControllerSwitch)]
    assert switches == [*names, PLUGIN]  # the registry, then back to the plug-in
    app.run(1, {0: [down(pygame.K_r)]})
    assert session.controller_name == PLUGIN  # R restarts with the current one
    line = next(t for t, _ in hud_lines(app._hud_state("none")) if t.startswith("controller"))
    assert "…" in line and line.endswith("Controller") and len(line) == 34  # as wide as fits


# ------------------------------------------------------------------ window


@pytest.mark.parametrize("desktop", [(1280, 720), (1366, 768), (1280, 800), (3840, 2160)])
def test_the_window_fits_the_desktop_and_shows_the_whole_panel(
    desktop: tuple[int, int], new_app: Any
) -> None:
    size = window_size(desktop)
    assert size[0] <= desktop[0] - 40 and size[1] <= desktop[1] - 110  # title and task bars
    app = new_app(size=size)
    app.session.sim.sensor.frames_captured = 0  # type: ignore[attr-defined]
    app.run(2)
    arena = app.scene.view
    w, h = app.session.level.arena.width_m, app.session.level.arena.height_m
    x0, y0 = arena.point(0.0, h)
    x1, y1 = arena.point(w, 0.0)
    assert x0 >= 0 and x1 <= app.scene.rect.right and y0 >= 0 and y1 <= size[1]
    assert app.painter.hud.bottom <= size[1]  # every panel line is on the window


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="X11/Wayland: Linux only")
def test_no_display_is_one_line_pointing_at_headless_replay(tmp_path: Path) -> None:
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER")
    }
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sandbox",
            "play",
            "paper-line",
            "--max-frames",
            "1",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "replay --headless" in lines[0] and "display" in lines[0]
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sandbox",
            "play",
            "paper-line",
            "--max-frames",
            "2",
            "--headless",
            "--backend",
            "kinematic",
            "--no-plots",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr  # ended as asked by --max-frames: exit 0, truncated
    assert (tmp_path / "summary.json").is_file()


def test_play_video_records_what_the_window_shows(tmp_path: Path, monkeypatch: Any) -> None:
    import av

    monkeypatch.setattr(app_module, "RealClock", app_module.FixedClock)
    video = tmp_path / "play.mp4"
    code = play_main(
        [
            "play",
            "paper-line",
            "--backend",
            "kinematic",
            "--max-frames",
            "60",
            "--out",
            str(tmp_path / "o"),
            "--no-plots",
            "--video",
            str(video),
        ]
    )
    assert code == 0  # --max-frames ends the session as the user asked
    with av.open(str(video)) as container:
        assert container.streams.video[0].codec_context.name == "h264"
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    assert len(frames) == 30  # 1 s of window time at 30 frames/s
    last = frames[-1].reshape(-1, 3).astype(int)
    for colour in ((236, 233, 224), (190, 55, 45)):  # the floor and the chassis
        assert (np.abs(last - colour).max(axis=1) <= 12).sum() >= 30


def test_window_gif_keeps_the_scene_colours(new_app: Any, tmp_path: Path) -> None:
    from PIL import Image, ImageSequence

    path = tmp_path / "w.gif"
    app = new_app(video=WindowRecorder(path))
    app.run(30, {0: [down(pygame.K_UP)], 20: [up(pygame.K_UP)]})
    app.close()
    with Image.open(path) as gif:
        frames = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(gif)]
    assert len(frames) == 5  # 0.5 s at 10 frames/s
    last = frames[-1].reshape(-1, 3).astype(int)
    for colour in ((236, 233, 224), (190, 55, 45)):  # the floor and the chassis: exact
        assert (np.abs(last - colour).max(axis=1) == 0).sum() >= 10
    path = np.abs(last - (40, 110, 200)).max(axis=1) <= 40  # the path, antialiased
    assert path.sum() >= 10


def test_bad_video_name_is_refused_before_the_window(tmp_path: Path) -> None:
    from sandbox.world.errors import SandboxError

    with pytest.raises(SandboxError, match=r"expected a \.mp4 or \.gif"):
        play_main(["play", "paper-line", "--video", str(tmp_path / "v.avi")])


def test_score_files_stay_in_the_data_folder(tmp_path: Path) -> None:
    scores = HighScores()
    assert scores.folder == tmp_path / "data"
    assert json.dumps(scores.data.model_dump(mode="json"))


def test_the_next_game_races_the_best_run_and_any_recording(
    tmp_path: Path, monkeypatch: Any, capsys: Any
) -> None:
    monkeypatch.setattr(app_module, "RealClock", app_module.FixedClock)
    game = [
        "play",
        "paper-line",
        "--backend",
        "kinematic",
        "--manual",
        "--no-compare",
        "--set",
        "timing.duration_s=1",
        "--max-frames",
        str(3 * 60 + 70),
        "--no-plots",
    ]
    assert play_main(
        [*game, "--out", str(tmp_path / "a"), "--name", "ann", "--record", str(tmp_path / "a.json")]
    ) in (0, 1)
    built: list[Any] = []
    real = app_module.PlayApp.__init__

    def spy(self: Any, *args: Any, **kwargs: Any) -> None:
        built.append(kwargs.get("ghost"))
        real(self, *args, **kwargs)

    monkeypatch.setattr(app_module.PlayApp, "__init__", spy)
    assert play_main([*game, "--out", str(tmp_path / "b"), "--name", "bob"]) in (0, 1)
    assert built[-1] is not None and built[-1].label == "best: ann"
    assert play_main(
        [*game, "--out", str(tmp_path / "c"), "--ghost", str(tmp_path / "a.json"), "--no-scores"]
    ) in (0, 1)
    assert built[-1] is not None and built[-1].label == "a"
    assert "high scores" in capsys.readouterr().out
