"""``skidsteer sweep``: its options and table (also ``python -m sandbox.tools.sweep``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sandbox.cli.options import Parser, int_at_least, positive_float, seed_type
from sandbox.outputs.paths import check_out_dir, safe_name
from sandbox.tools.sweep.execute import run_sweep
from sandbox.tools.sweep.outputs import SweepResult, statistics
from sandbox.tools.sweep.plan import SweepConfig, parse_grid
from sandbox.tools.sweep.randomize import RANDOMIZE_OPTIONS, parse_randomize
from sandbox.world.errors import SandboxError


def add_sweep_command(sub: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to ``skidsteer``'s subparsers; returns its parser."""
    names = ", ".join(f"{k} (default {v[0]:g})" for k, v in RANDOMIZE_OPTIONS.items())
    sweep: argparse.ArgumentParser = sub.add_parser(
        "sweep",
        help="Monte Carlo over seeds, randomisations and parameter grids, in parallel",
        description="Run one level and controller over seeds, randomisations and grids of "
        "level fields or controller parameters, in parallel. Writes sweep.csv (a row per "
        "run, as runs finish), sweep.parquet (with pyarrow), sweep.json and errors.png. "
        "Exit code 0 when every run passed, 1 when some did not, 2 on bad input, 130 when "
        "interrupted (finished runs are kept).",
    )
    sweep.add_argument("level", help="a level file, or the name of a shipped level")
    sweep.add_argument(
        "--controller",
        "-c",
        help="controller name or FILE.py:CLASS / MODULE:CLASS (default: the level's)",
    )
    sweep.add_argument(
        "--seeds",
        "-n",
        type=int_at_least(1, 10_000_000),
        default=1,
        metavar="N",
        help="number of seeds (default 1)",
    )
    sweep.add_argument(
        "--first-seed", type=seed_type, metavar="S", help="first seed (default: the level's seed)"
    )
    sweep.add_argument(
        "--grid",
        "-g",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="sweep a level field (dotted path, as --set) or a controller "
        "parameter (param.NAME) over values; repeat for a product",
    )
    sweep.add_argument(
        "--randomize",
        "-r",
        action="append",
        default=[],
        metavar="NAME[=S],...",
        help=f"randomise from the seed: {names}",
    )
    sweep.add_argument(
        "--param",
        "-p",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="controller parameter for every run",
    )
    sweep.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a level field for every run",
    )
    sweep.add_argument(
        "--backend",
        "-b",
        default="physics",
        help="simulation backend: physics (default) or kinematic",
    )
    sweep.add_argument("--duration", type=positive_float, metavar="S", help="run length [s]")
    sweep.add_argument(
        "--workers",
        "-j",
        type=int_at_least(1, 1024),
        default=1,
        metavar="K",
        help="worker processes (default 1)",
    )
    sweep.add_argument(
        "--executor",
        choices=("local", "ray"),
        default="local",
        help="local processes (default) or a Ray cluster",
    )
    sweep.add_argument(
        "--ray-address",
        metavar="ADDR",
        help="Ray cluster address, e.g. ray://HEAD:10001 (default: RAY_ADDRESS or a local Ray)",
    )
    sweep.add_argument(
        "--ray-timeout",
        type=positive_float,
        default=30.0,
        metavar="S",
        help="give up connecting to the Ray cluster after S seconds (default 30)",
    )
    sweep.add_argument(
        "--out",
        "-o",
        metavar="DIR",
        help="output folder (default: runs/sweep-LEVEL-CONTROLLER-BACKEND)",
    )
    sweep.add_argument(
        "--logs",
        action="store_true",
        help="also keep every run's log.csv and summary.json (out/runs/)",
    )
    sweep.add_argument(
        "--batch",
        type=int_at_least(0, 4096),
        default=0,
        metavar="N",
        help="step up to N runs of a grid point together in one pymunk space "
        "(physics backend; same results, less time per run)",
    )
    sweep.add_argument("--no-plots", action="store_true", help="skip errors.png")
    sweep.add_argument("--quiet", "-q", action="store_true", help="no progress bar or table")
    sweep.set_defaults(func=cmd_sweep)
    return sweep


def cmd_sweep(args: argparse.Namespace) -> int:
    """``skidsteer sweep``: returns the exit code."""
    from controllers.plugins import controller_label
    from sandbox.cli.options import parse_params
    from sandbox.world.level import load_level
    from sandbox.world.shipped import resolve_level

    path = resolve_level(args.level)
    level = load_level(path, args.set)
    controller = args.controller or level.controller.name
    out = check_out_dir(
        Path(args.out)
        if args.out
        else Path("runs")
        / safe_name(f"sweep-{level.name}-{controller_label(controller)}-{args.backend}")
    )
    config = SweepConfig(
        level_file=str(path),
        controller=controller,
        seeds=args.seeds,
        first_seed=args.first_seed,
        grid=parse_grid(args.grid),
        randomize=parse_randomize(args.randomize),
        params=parse_params(args.param),
        overrides=list(args.set),
        backend=args.backend,
        duration_s=args.duration,
        workers=args.workers,
        executor=args.executor,
        ray_address=args.ray_address,
        ray_timeout_s=args.ray_timeout,
        out_dir=out,
        logs=args.logs,
        plots=not args.no_plots,
        batch=args.batch,
    )
    result = run_sweep(config, progress=not args.quiet)
    if not args.quiet:
        print(format_table(result))
    if result.interrupted:
        print(
            f"skidsteer: interrupted: {len(result.rows)} of {result.total} runs finished "
            f"and kept in {out / 'sweep.csv'}",
            file=sys.stderr,
        )
    return result.exit_code


def format_table(result: SweepResult) -> str:
    """A short text table: one line per grid point."""

    def cm(entry: Mapping[str, Any] | None, key: str) -> str:
        return "n/a" if entry is None else f"{100 * entry[key]:.2f}"

    lines = [
        f"{'grid point':<32} {'runs':>5} {'passed':>7} {'err':>4} "
        f"{'max-after-settle [cm] p50/p95/max':>34} {'rms [cm] mean':>14}",
    ]
    for g in statistics(result):
        after = g["max_position_error_after_settle_m"]
        rms = g["rms_position_error_m"]
        spread = (
            "n/a"
            if after is None
            else (f"{cm(after, 'median')}/{cm(after, 'p95')}/{cm(after, 'max')}")
        )
        lines.append(
            f"{(g['label'] or 'all runs')[:32]:<32} {g['runs']:>5} {g['passed']:>7} "
            f"{g['errors']:>4} {spread:>34} {cm(rms, 'mean'):>14}"
        )
    out = result.config.out_dir
    lines.append(
        f"{sum(bool(r.get('passed')) for r in result.rows)}/{len(result.rows)} runs "
        f"passed in {result.wall_time_s:.1f} s" + (f" -> {out}" if out else "")
    )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sandbox.tools.sweep``: the ``sweep`` subcommand on its own."""
    parser = Parser(prog="skidsteer")
    add_sweep_command(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["sweep", *(sys.argv[1:] if argv is None else argv)])
    try:
        code: int = args.func(args)
    except SandboxError as exc:
        print(f"skidsteer: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("skidsteer: interrupted", file=sys.stderr)
        return 130
    return code
