"""The ``skidsteer play`` and ``skidsteer replay`` subcommands.

``add_play_commands`` adds both to the main parser. Importing this module is cheap: the
simulation is imported when a command runs, and pygame only when a window opens, so
``replay --headless`` runs without it. Without a display, ``play`` (and ``replay``
without ``--headless``) stop with a one-line error (exit code 2) instead of running an
invisible window; ``play --headless`` runs one on purpose (scripts).

Exit codes are those of ``skidsteer run``: 0 the level's criteria hold, 1 they do not,
2 bad input (raised as ``SandboxError``, printed by the main entry point), 3 a replay did
not reproduce its recording's log, 130 interrupted (SIGINT or SIGTERM: the outputs and
the recording are written first). A session the user ends before the level's duration
(Esc, the window's close button, ``--max-frames``) is not a fault: its summary says
``"truncated": true`` and the criteria are judged on the part that ran.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandbox.world.errors import SandboxError

if TYPE_CHECKING:  # the simulation stack is imported when a command runs, not to parse
    from sandbox.play.game import GameResult
    from sandbox.play.ghost import Ghost
    from sandbox.play.scores import HighScores
    from sandbox.play.session import Session
    from sandbox.world.level import Level

EXIT_DIVERGED = 3
"""Exit code of a replay whose log differs from the recorded one."""


def add_play_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``play`` and ``replay`` subcommands to the main parser's subparsers."""
    play = sub.add_parser(
        "play",
        help="drive a level interactively in a window (keyboard override, game, record)",
        description="Open a window on a level: the controller drives (AUTOPILOT) and the "
        "arrow keys or WASD override it while held; Space switches the autopilot off. "
        "With --manual it is a game: you drive, and at the end your figures are ranked "
        "against every registered controller's on the same level. Press H in the window "
        "for the keys. At the end the outputs of `skidsteer run` are written to --out.",
    )
    from sandbox.cli.options import add_run_options

    add_run_options(play)
    play.add_argument(
        "--manual",
        action="store_true",
        help="play it yourself: autopilot off, ranked against the controllers",
    )
    play.add_argument("--record", metavar="FILE", help="record the session's inputs (JSON)")
    play.add_argument(
        "--max-frames", type=int, metavar="N", help="end the session after N frames (automation)"
    )
    play.add_argument(
        "--speed",
        type=float,
        default=1.0,
        metavar="X",
        help="initial simulation speed (default 1: real time)",
    )
    play.add_argument("--out", "-o", metavar="DIR", help="output folder (default: runs/play-LEVEL)")
    play.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    play.add_argument(
        "--no-compare", action="store_true", help="do not run the controllers to rank a game"
    )
    play.add_argument(
        "--headless",
        action="store_true",
        help="no visible window (SDL's dummy driver; for scripts)",
    )
    play.add_argument(
        "--video", metavar="FILE", help="record what the window shows: .mp4 (H.264) or .gif"
    )
    play.add_argument(
        "--ghost",
        metavar="FILE",
        help="race a recording (--record FILE) of this level, drawn faintly "
        "(a --manual game races the level's best run by default)",
    )
    play.add_argument("--name", metavar="NAME", help="enter a high score under NAME without asking")
    play.add_argument(
        "--no-scores", action="store_true", help="keep no high scores and race no ghost by default"
    )
    play.set_defaults(func=cmd_play)

    replay = sub.add_parser(
        "replay",
        help="replay a recorded play session, in a window or headless",
        description="Rebuild a session from a --record file (level content, backend, seed, "
        "controller and every per-step input) and reproduce its log bit for bit, writing "
        "the outputs of `skidsteer run` to --out. Exit code 3 when the log differs from "
        "the recorded one.",
    )
    replay.add_argument("file", help="a recording written by `skidsteer play --record`")
    replay.add_argument("--headless", action="store_true", help="no window")
    replay.add_argument(
        "--out", "-o", metavar="DIR", help="output folder (default: runs/replay-LEVEL)"
    )
    replay.add_argument(
        "--max-frames",
        type=int,
        metavar="N",
        help="close the window after N frames (the rest replays headless)",
    )
    replay.add_argument(
        "--speed",
        type=float,
        default=1.0,
        metavar="X",
        help="initial simulation speed in the window (default 1)",
    )
    replay.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    replay.add_argument(
        "--no-compare",
        action="store_true",
        help="do not rank a recorded game against the controllers",
    )
    replay.set_defaults(func=cmd_replay)


def _check_positive(name: str, value: float | None) -> None:
    if value is not None and not value > 0:
        raise SandboxError(f"{name} must be positive (got {value})")


def rank_game(session: Session, summary: dict[str, Any]) -> GameResult:
    """Rank a finished game against every registered controller, for as long as it ran."""
    from sandbox.play.game import compare_with_controllers

    sim = session.sim
    return compare_with_controllers(
        session.level,
        summary,
        backend=sim.backend_name,
        seed=sim.seed,
        duration_s=sim.time if sim.time > 0 else sim.duration_s,
        autopilot_share=session.autopilot_share,
    )


def cmd_play(args: argparse.Namespace) -> int:
    """``skidsteer play``."""
    from controllers.plugins import resolve_controller
    from sandbox.cli.options import parse_params
    from sandbox.play.session import PlaySetup, Session
    from sandbox.world.level import load_level
    from sandbox.world.shipped import resolve_level

    _check_positive("--speed", args.speed)
    _check_positive("--duration", args.duration)
    if args.max_frames is not None and args.max_frames < 0:
        raise SandboxError(f"--max-frames must not be negative (got {args.max_frames})")
    path = resolve_level(args.level)
    overrides = tuple(args.set or [])
    level = load_level(path, overrides)
    name = args.controller or level.controller.name
    resolve_controller(name)  # unknown names and broken plug-ins fail before the window
    video = Path(args.video) if args.video else None
    if video is not None:
        from sandbox.outputs.encode import check_video_path

        check_video_path(video)
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    from sandbox.play.window import open_window

    screen = open_window(f"skidsteer play - {level.name}", headless=args.headless)
    _calibrate_with_notice(level, screen)
    session = Session(
        PlaySetup(
            level=level,
            controller=name,
            params=parse_params(args.param or []),
            backend=args.backend,
            seed=args.seed,
            duration_s=args.duration,
            level_file=str(path),
            overrides=overrides,
            manual=args.manual,
        )
    )
    from sandbox.outputs.paths import check_out_dir, check_out_file, safe_name
    from sandbox.play.app import PlayApp
    from sandbox.play.capture import WindowRecorder

    out = check_out_dir(
        Path(args.out) if args.out else Path("runs") / safe_name(f"play-{level.name}")
    )
    record = check_out_file(Path(args.record), "--record") if args.record else None
    scores = None if args.no_scores else _high_scores()
    ghost = _ghost(args, session, scores, screen)
    app = PlayApp(
        session,
        manual=args.manual,
        speed=args.speed,
        compare=None if args.no_compare else rank_game,
        screen=screen,
        ghost=ghost,
        scores=scores if args.manual else None,
        player_name=args.name,
        video=None if video is None else WindowRecorder(video),
    )
    print(
        f"play {level.name}: Esc or closing the window ends the session, Ctrl-C "
        "interrupts it (outputs kept)",
        flush=True,
    )
    try:
        try:
            app.run(max_frames=args.max_frames)
        except KeyboardInterrupt:  # keep the outputs and the recording, then exit 130
            summary = judge_truncated(session, session.summary())
            summary["interrupted"] = True
            _write_and_report(session, summary, None, out, True, record)
            raise KeyboardInterrupt(f"play session outputs kept in {out}") from None
        result = app.finish()
    finally:
        app.close()
    if video is not None:
        print(f"video -> {video}")
    summary = judge_truncated(session, result.summary)
    code = _write_and_report(session, summary, result.game, out, args.no_plots, record)
    if result.scores:
        print("\n".join(result.scores))
    return 0 if summary["truncated"] and not summary.get("error") else code


def judge_truncated(session: Session, summary: dict[str, Any]) -> dict[str, Any]:
    """Mark a session the user ended early as truncated, judged on the part that ran.

    Ending a session (Esc, the close button, ``--max-frames``) is what the user asked,
    not a run fault: ``error`` is cleared, ``truncated`` is set, ``criteria_judged``
    says over how long, and ``passed`` holds when the criteria hold on those steps.
    """
    sim = session.sim
    summary["truncated"] = not sim.done
    if sim.done:
        summary["criteria_judged"] = f"on the whole run ({sim.duration_s:g} s)"
        return summary
    summary["error"] = None
    summary["criteria_judged"] = (
        f"on the {sim.time:.3f} s that ran of the level's {sim.duration_s:g} s"
    )
    summary["passed"] = len(sim.log) > 0 and all(c["passed"] for c in summary["criteria"].values())
    return summary


def _calibrate_with_notice(level: Level, screen: Any) -> None:
    """Say so, in the window and the terminal, before a camera calibration that takes time."""
    camera = level.sensor.camera
    if level.sensor.kind != "vision" or camera.calibration != "auto":
        return
    from sandbox.sensing.vision.calibration_cache import cache_dir, is_cached

    if is_cached(camera, level.arena):
        return
    from sandbox.play.painter import show_notice

    print(f"calibrating the camera (a few seconds, once: cached in {cache_dir()})", file=sys.stderr)
    show_notice(
        screen,
        "calibrating the camera...",
        ["a few seconds, once for this camera: the result is cached"],
    )


def _high_scores() -> HighScores:
    from sandbox.play.scores import HighScores

    return HighScores()


def _ghost(
    args: argparse.Namespace, session: Session, scores: HighScores | None, screen: Any
) -> Ghost | None:
    """The ghost to race: ``--ghost FILE``, else in a game the level's best run, if any."""
    from sandbox.play.ghost import ghost_from_recording, load_ghost
    from sandbox.play.painter import show_notice
    from sandbox.play.record import load_recording
    from sandbox.play.scores import level_key

    if args.ghost:
        show_notice(screen, "loading the ghost...", [str(args.ghost)])
        return load_ghost(Path(args.ghost), session.level)
    if not args.manual or scores is None:
        return None
    best = scores.best_recording(level_key(session.level, session.sim.backend_name))
    if best is None:
        return None
    entry, path = best
    show_notice(screen, "loading the ghost...", [f"the best run, by {entry.name}"])
    return ghost_from_recording(load_recording(path), f"best: {entry.name}")


def cmd_replay(args: argparse.Namespace) -> int:
    """``skidsteer replay``."""
    from sandbox.play.record import load_recording
    from sandbox.play.session import PlaySetup, ReplayCursor, Session, replay_matches

    _check_positive("--speed", args.speed)
    recording = load_recording(Path(args.file))
    session = Session(PlaySetup.from_recording(recording))
    cursor = ReplayCursor(recording.inputs)
    if args.headless:
        cursor.drain(session)
    else:
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        from sandbox.play.app import PlayApp

        app = PlayApp(
            session,
            replay=cursor,
            speed=args.speed,
            title=f"skidsteer replay - {session.level.name}",
        )
        try:
            app.run(max_frames=args.max_frames)
        finally:
            app.close()
        cursor.drain(session)  # whatever the window did not show, so the outputs are whole
    summary = judge_truncated(session, session.summary())
    game = None
    if recording.manual and not args.no_compare and len(session.sim.log):
        game = rank_game(session, summary)
    from sandbox.outputs.paths import check_out_dir, safe_name

    out = check_out_dir(
        Path(args.out) if args.out else Path("runs") / safe_name(f"replay-{session.level.name}")
    )
    code = _write_and_report(session, summary, game, out, args.no_plots, None)
    if not replay_matches(session, recording):
        print(
            f"skidsteer: error: the replay's log differs from the one recorded in {args.file}",
            file=sys.stderr,
        )
        return EXIT_DIVERGED
    return 0 if summary["truncated"] and not summary.get("error") else code


def _write_and_report(
    session: Session,
    summary: dict[str, Any],
    game: GameResult | None,
    out: Path,
    no_plots: bool,
    record: Path | None,
) -> int:
    from sandbox.cli.options import print_summary
    from sandbox.sim.runner import RunResult, write_outputs

    result = RunResult(summary, session.sim, out)
    result.files = write_outputs(result, out, plots=not no_plots)
    if game is not None:
        (out / "game.json").write_text(
            json.dumps(game.to_json(), indent=2) + "\n", encoding="utf-8"
        )
    if record is not None:
        session.recording().save(record)
    print_summary(summary, out)
    if game is not None:
        print("\n".join(game.table()))
    if record is not None:
        print(f"recorded -> {record}")
    if summary.get("error"):
        print(f"skidsteer: {summary['error']}", file=sys.stderr)
    return result.exit_code
