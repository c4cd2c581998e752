"""``skidsteer leaderboard``: every shipped level x controller x seed, ranked.

The runs go through the sweep's executor (``sandbox.tools.sweep.execute``), in worker
processes or on Ray; the score, the ranking and the outputs are
:mod:`sandbox.outputs.leaderboard`'s.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import tomllib
from pathlib import Path
from typing import Any

from sandbox.cli.options import int_at_least, positive_float

DEFAULT_COMMAND = "skidsteer leaderboard --out docs"
"""The command that regenerates ``docs/leaderboard.md``."""


def add_leaderboard_command(sub: Any) -> argparse.ArgumentParser:
    """Add the ``leaderboard`` subcommand to ``skidsteer``'s subparsers."""
    board: argparse.ArgumentParser = sub.add_parser(
        "leaderboard",
        help="every shipped level x controller x seed, ranked against kanayama",
        description="Run every shipped level (or the LEVELs given) x every registered "
        "controller (or --controllers, plug-in specs too) x N seeds in parallel, and write "
        "leaderboard.md, leaderboard.json and leaderboard-heatmap.png: controllers ranked "
        "by failed runs, then by the mean over levels of their RMS error relative to "
        f"kanayama's. `{DEFAULT_COMMAND}` regenerates docs/leaderboard.md.",
    )
    board.add_argument(
        "levels",
        nargs="*",
        metavar="LEVEL",
        help="level files or names (default: every shipped level)",
    )
    board.add_argument(
        "--controllers",
        "-c",
        metavar="A,B,C",
        help="comma-separated names or FILE.py:CLASS / MODULE:CLASS specs "
        "(default: every registered controller); kanayama is always added",
    )
    board.add_argument(
        "--seeds",
        "-n",
        type=int_at_least(1, 10_000_000),
        default=1,
        metavar="N",
        help="seeds 0..N-1 per level and controller (default 1)",
    )
    board.add_argument("--backend", "-b", default="physics", help="physics (default) or kinematic")
    board.add_argument(
        "--duration",
        type=positive_float,
        metavar="S",
        help="run length [s] (default: each level's)",
    )
    board.add_argument(
        "--workers",
        "-j",
        type=int_at_least(1, 1024),
        default=os.cpu_count() or 1,
        metavar="K",
        help="worker processes (default: one per core)",
    )
    board.add_argument(
        "--executor",
        choices=("local", "ray"),
        default="local",
        help="local processes (default) or a Ray cluster",
    )
    board.add_argument(
        "--out",
        "-o",
        default="runs/leaderboard",
        metavar="DIR",
        help="output folder (default: runs/leaderboard)",
    )
    board.add_argument("--no-plots", action="store_true", help="skip the heatmap")
    board.add_argument("--quiet", "-q", action="store_true", help="no progress bar or table")
    board.set_defaults(func=cmd_leaderboard)
    return board


def cmd_leaderboard(args: argparse.Namespace) -> int:
    """``skidsteer leaderboard``: 0 when every run passed, 1 otherwise."""
    from controllers import CONTROLLERS, make_controller
    from controllers.plugins import portable_spec
    from sandbox.outputs.leaderboard import REFERENCE, BoardRun, write_leaderboard
    from sandbox.sim.runner import controller_parameters
    from sandbox.tools.sweep.execute import execute_jobs
    from sandbox.tools.sweep.plan import SweepJob
    from sandbox.world.errors import SweepError
    from sandbox.world.level import validate_level
    from sandbox.world.shipped import resolve_level, shipped_levels

    paths = [resolve_level(a) for a in args.levels] if args.levels else shipped_levels()
    names = (
        [c.strip() for c in args.controllers.split(",") if c.strip()]
        if args.controllers
        else list(CONTROLLERS)
    )
    if REFERENCE not in names:
        names.insert(0, REFERENCE)
    jobs: list[SweepJob] = []
    meta: list[tuple[str, str]] = []
    for path in paths:
        try:
            raw = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise SweepError(f"{path}: cannot read: {exc}") from None
        level = validate_level(raw, source=str(path))
        for name in names:  # bad specs or parameters fail here, before any run
            make_controller(portable_spec(name), controller_parameters(level, name, None))
            for seed in range(args.seeds):
                jobs.append(
                    SweepJob(
                        len(jobs),
                        raw,
                        str(path),
                        name,
                        portable_spec(name),
                        {},
                        {},
                        seed,
                        {},
                        args.backend,
                        args.duration,
                    )
                )
                meta.append((level.name, name))
    rows, stop = execute_jobs(jobs, workers=args.workers, executor=args.executor)
    found: dict[int, dict[str, Any]] = {}
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="run", desc="leaderboard", disable=None)
    try:
        for row in rows:
            found[int(row["run"])] = row
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        print(
            f"skidsteer: interrupted: {len(found)} of {len(jobs)} runs finished; nothing written",
            file=sys.stderr,
        )
        return 130
    finally:
        stop()
        if bar is not None:
            bar.close()
    board_runs = [
        BoardRun(
            meta[i][0],
            meta[i][1],
            jobs[i].seed,
            row.get("rms_position_error_m"),
            row.get("max_position_error_after_settle_m"),
            bool(row.get("passed")),
            row.get("error"),
        )
        for i, row in sorted(found.items())
    ]
    command = DEFAULT_COMMAND if _is_default(args) else "skidsteer " + shlex.join(sys.argv[1:])
    board, files = write_leaderboard(
        board_runs,
        Path(args.out),
        backend=args.backend,
        seeds=args.seeds,
        command=command,
        plots=not args.no_plots,
    )
    if not args.quiet:
        for s in board:
            score = "n/a" if s.score is None else f"{s.score:.2f}"
            print(
                f"{s.rank:>3}. {s.controller:<28} score {score:>6}  "
                f"passed {s.runs - s.failed}/{s.runs}"
            )
        print(f"-> {', '.join(str(f) for f in files)}")
    return 0 if all(r.passed for r in board_runs) else 1


def _is_default(args: argparse.Namespace) -> bool:
    """Whether these are the options of the documented regeneration command."""
    return (
        not args.levels
        and not args.controllers
        and args.seeds == 1
        and args.backend == "physics"
        and args.duration is None
        and Path(args.out) == Path("docs")
    )
