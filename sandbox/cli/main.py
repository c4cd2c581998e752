"""The ``skidsteer`` command line (also ``python -m sandbox``).

Exit codes, one meaning each: 0 the level's pass criteria hold (or a session ended as
the user asked), 1 they do not, 2 bad input (a one-line message, no traceback), 3 the
run stopped early on an error (its log and summary are still written), 130 interrupted
by SIGINT (Ctrl-C) or SIGTERM (what finished is kept).
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path

from sandbox.cli.camera import cmd_calibrate, cmd_frames
from sandbox.cli.options import (
    Parser,
    add_run_options,
    int_at_least,
    level_or_default,
    parse_params,
    print_summary,
    seed_type,
)
from sandbox.cli.signals import EXIT_INTERRUPTED, sigterm_as_interrupt
from sandbox.outputs.paths import check_out_dir, check_out_file, safe_name
from sandbox.world.errors import SandboxError
from sandbox.world.shipped import resolve_level, shipped_levels

# ----------------------------------------------------------------------------- commands


def cmd_run(args: argparse.Namespace) -> int:
    """``skidsteer run``."""
    from controllers.plugins import controller_label
    from sandbox.sim.runner import run_level
    from sandbox.world.level import load_level

    if args.from_summary:
        from sandbox.cli.rerun import rerun_from

        rerun = rerun_from(args)
        level, level_file, controller = rerun.level, rerun.level_file, rerun.controller
        params, backend, seed = rerun.params, rerun.backend, rerun.seed
        duration, overrides = rerun.duration_s, rerun.overrides
    else:
        if not args.level:
            raise SandboxError("run: give a LEVEL (a file or a shipped level's name) or --from")
        path = resolve_level(args.level)
        overrides = list(args.set or [])
        level = load_level(path, overrides)
        level_file, controller = str(path), args.controller or level.controller.name
        params, backend = parse_params(args.param or []), args.backend
        seed, duration = args.seed, args.duration
    label = controller_label(controller)
    out = check_out_dir(
        Path(args.out)
        if args.out
        else Path("runs")
        / safe_name(f"{level.name}-{label}-{backend}" + ("-rerun" if args.from_summary else ""))
    )
    result = run_level(
        level,
        controller=controller,
        params=params,
        backend=backend,
        seed=seed,
        duration_s=duration,
        out_dir=out,
        plots=not args.no_plots,
        progress=not args.quiet,
        level_file=level_file,
        video=Path(args.video) if args.video else None,
        overrides=overrides,
    )
    for warning in result.summary.get("warnings", []):
        print(f"skidsteer: warning: {level_file}: trajectory: {warning}", file=sys.stderr)
    if not args.quiet:
        print_summary(result.summary, out)
        if args.video:
            print(f"video -> {args.video}")
    if result.summary.get("error"):
        print(f"skidsteer: error: {result.summary['error']}", file=sys.stderr)
    return result.exit_code


def cmd_list(args: argparse.Namespace) -> int:
    """``skidsteer list``."""
    from controllers import CONTROLLERS
    from sandbox.backends import BACKENDS

    print("levels:")
    for path in shipped_levels():
        try:
            description = tomllib.loads(path.read_text(encoding="utf-8")).get("description", "")
        except (OSError, tomllib.TOMLDecodeError):
            description = "(unreadable)"
        print(f"  {path.stem:<28} {description}")
    print("controllers:")
    for name, description in CONTROLLERS.describe().items():
        print(f"  {name:<28} {description}")
    from controllers.plugins import describe_plugins

    plugins = describe_plugins()
    if plugins:
        print("installed controller plug-ins (entry points 'skidsteer.controllers'):")
        for name, description in plugins.items():
            print(f"  {name:<28} {description}")
    print("backends:")
    for name, description in BACKENDS.describe().items():
        print(f"  {name:<28} {description}")
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    """``skidsteer schema``."""
    from sandbox.world.level import Level

    if args.markdown:
        from sandbox.outputs.docs import level_reference

        print(level_reference(), end="")
    else:
        schema = Level.model_json_schema()
        schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
        print(json.dumps(schema, indent=2))
    return 0


def cmd_identify(args: argparse.Namespace) -> int:
    """``skidsteer identify``."""
    from sandbox.tools.identify import fits_by_turn_direction, icr_map, identify_icr, on_patch

    level = level_or_default(args.level, args.set or [])
    if args.patch is not None:
        try:
            level = on_patch(level, args.patch)
        except ValueError as exc:
            raise SandboxError(f"--patch: {exc}") from None
    try:
        fit = identify_icr(level, speed_mps=args.speed)
    except ValueError as exc:
        raise SandboxError(f"--speed: {exc}") from None
    data = fit.to_json()
    data["fitted_at"] = "reference" if args.speed is None else f"{args.speed} m/s"
    data["floor"] = "robot" if args.patch is None else args.patch
    turns = fits_by_turn_direction(fit)
    for name, one_way in turns.items():
        part = one_way.to_json()
        del part["manoeuvres"]  # the ones above, of this direction
        data[f"{name}_turns"] = part
    if args.json:
        data["map"] = icr_map(level)
        print(json.dumps(data, indent=2))
    else:
        d = level.robot.track_gauge_m
        floor = "its own floor" if args.patch is None else f"the floor of patch {args.patch!r}"
        print(f"ICR identification of {level.robot.name} on {floor} (track gauge d = {d:.4f} m)")
        print("  one symmetric fit to left and right turns:")
        print(f"  y_ICRl = {data['y_icr_left_m']:+.4f} m   (track line at {+d / 2:+.4f} m)")
        print(f"  y_ICRr = {data['y_icr_right_m']:+.4f} m   (track line at {-d / 2:+.4f} m)")
        print(f"  x_ICRv = {data['x_icr_v_m']:+.4f} m")
        print(f"  chi    = {data['chi']:.4f}   (effective gauge / real gauge)")
        for name, one_way in turns.items():
            print(
                f"  {name} turns alone: y_ICRl = {one_way.y_icr_left_m:+.4f} m, "
                f"y_ICRr = {one_way.y_icr_right_m:+.4f} m, "
                f"x_ICRv = {one_way.x_icr_v_m:+.4f} m"
            )
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """``skidsteer compare``."""
    import shlex

    from controllers.plugins import resolve_controller
    from sandbox.outputs.compare import CompareInterrupted, compare, write_comparison
    from sandbox.world.level import load_level

    paths = [resolve_level(a) for a in args.levels] if args.levels else shipped_levels()
    levels = [(load_level(p, args.set or []), str(p)) for p in paths]
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    if not names:
        raise SandboxError(f"--controllers {args.controllers!r}: expected one name or more")
    if not levels:
        raise SandboxError("compare: no level given and no shipped level found")
    for name in names:
        resolve_controller(name)  # unknown names and broken plug-ins fail before any run
    params = parse_params(args.param or [])
    out = check_out_dir(Path(args.out))
    junit = check_out_file(Path(args.junit), "--junit") if args.junit else None
    seeds = list(range(args.seeds)) if args.seeds else None
    command = "skidsteer compare " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    try:
        runs = compare(
            levels, names, backend=args.backend, seeds=seeds, params=params, progress=not args.quiet
        )
    except CompareInterrupted as stop:  # keep the finished rows; plots would take too long
        write_comparison(stop.runs, out, args.backend, command, junit, plots=False)
        raise KeyboardInterrupt(
            f"{len(stop.runs)} finished runs kept in {out / 'comparison.md'}"
        ) from None
    write_comparison(runs, out, args.backend, command, junit)
    failed = [r for r in runs if not r.summary["passed"]]
    crashed = [r for r in runs if r.summary.get("error")]
    if not args.quiet:
        print((out / "comparison.md").read_text(encoding="utf-8"))
        print(f"{len(runs) - len(failed)}/{len(runs)} runs passed -> {out}")
    for run in crashed:
        print(
            f"skidsteer: error: {run.level} {run.controller} seed {run.seed}: "
            f"{run.summary['error']}",
            file=sys.stderr,
        )
    return 3 if crashed else 1 if failed else 0


# ------------------------------------------------------------------------------ parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = Parser(
        prog="skidsteer",
        description="Trajectory tracking on skid-steering robots: a pymunk sandbox.",
        epilog="exit codes: 0 passed (or ended as asked), 1 criteria failed, 2 bad input, "
        "3 run stopped early on an error, 130 interrupted",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser(
        "run",
        help="run a level headless and write log.csv, summary.json and plots",
        description="Run a level headless. Writes log.csv, summary.json, trajectory.png and "
        "errors.png into --out. Exit code 0 when the level's pass criteria hold, 1 when "
        "they do not, 2 on bad input, 3 when the run stopped early.",
    )
    add_run_options(run, level_optional=True)
    run.add_argument(
        "--from",
        dest="from_summary",
        metavar="SUMMARY",
        help="rerun a run from its summary.json (level, controller, parameters, "
        "backend, seed and duration as recorded): the same log, bit for bit",
    )
    run.add_argument("--out", "-o", metavar="DIR", help="output folder (default: runs/NAME)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument(
        "--video",
        metavar="FILE",
        help="record the overhead camera's view "
        "(.mp4 or .gif), with the reference and the path drawn",
    )
    run.add_argument("--quiet", "-q", action="store_true", help="no progress bar or summary")
    run.set_defaults(func=cmd_run)

    lst = sub.add_parser(
        "list",
        help="list levels, controllers and backends",
        description="List the shipped levels, controllers and backends.",
    )
    lst.set_defaults(func=cmd_list)

    schema = sub.add_parser(
        "schema",
        help="print the level file schema as JSON Schema",
        description="Print the level schema as JSON Schema (for editors that complete TOML), "
        "or as the Markdown reference with --markdown.",
    )
    schema.add_argument("--markdown", action="store_true", help="print docs/levels.md instead")
    schema.set_defaults(func=cmd_schema)

    cmp_ = sub.add_parser(
        "compare",
        help="run controllers side by side on levels; tables, plots, JUnit",
        description="Run every level x controller (x seed) and write comparison.md, "
        "comparison.json and one error-overlay plot per level. Without LEVEL: every shipped "
        "level. Exit code 1 when any run fails its level's pass criteria.",
    )
    cmp_.add_argument("levels", nargs="*", metavar="LEVEL", help="level files or names")
    cmp_.add_argument(
        "--controllers",
        "-c",
        required=True,
        metavar="A,B,C",
        help="comma-separated controller names",
    )
    cmp_.add_argument("--backend", "-b", default="physics", help="physics (default) or kinematic")
    cmp_.add_argument(
        "--seeds",
        type=int_at_least(1, 1_000_000),
        metavar="N",
        help="run seeds 0..N-1 (default: each level's own seed)",
    )
    cmp_.add_argument(
        "--param",
        "-p",
        action="append",
        metavar="NAME=VALUE",
        help="a parameter for every controller",
    )
    cmp_.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override a field of every level"
    )
    cmp_.add_argument(
        "--out",
        "-o",
        default="runs/compare",
        metavar="DIR",
        help="output folder (default: runs/compare)",
    )
    cmp_.add_argument("--junit", metavar="FILE", help="also write a JUnit XML report")
    cmp_.add_argument("--quiet", "-q", action="store_true", help="no progress bar or table")
    cmp_.set_defaults(func=cmd_compare)

    ident = sub.add_parser(
        "identify",
        help="fit the ICRs of a level's robot on the physics backend",
        description="Drive the physics backend through constant wheel-speed manoeuvres "
        "and fit y_ICRl, y_ICRr, x_ICRv (Martinez et al. 2005) and chi = (y_ICRl - y_ICRr)/d.",
    )
    ident.add_argument("level", nargs="?", help="a level file or name (default: the RP6)")
    ident.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a level field, e.g. robot.mu_lat=1.2",
    )
    ident.add_argument(
        "--patch",
        metavar="NAME",
        help="fit on the floor of the level's terrain patch NAME (default: the robot's own)",
    )
    ident.add_argument(
        "--speed",
        type=float,
        metavar="M_PER_S",
        help="fit at this belt speed [m/s] (default: the level's reference speeds and turn rates)",
    )
    ident.add_argument(
        "--json",
        action="store_true",
        help="print JSON, with the ICRs over a grid of speeds and turn radii",
    )
    ident.set_defaults(func=cmd_identify)

    cal = sub.add_parser(
        "calibrate",
        help="calibrate a level's overhead camera from rendered checkerboards",
        description="Render checkerboard views through the level's camera model "
        "([sensor.camera]), run OpenCV's calibration, and save a calibration file that a "
        "level can reference ([sensor.camera] calibration = FILE).",
    )
    cal.add_argument("level", nargs="?", help="a level file or name (default: the default camera)")
    cal.add_argument(
        "--out",
        "-o",
        default="calibration.json",
        metavar="FILE",
        help="calibration file to write (default: calibration.json)",
    )
    cal.add_argument(
        "--views", type=int_at_least(1, 1000), default=16, help="held board views (default 16)"
    )
    cal.add_argument("--seed", type=seed_type, default=0, help="seed of the board poses and noise")
    cal.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a level field, e.g. sensor.camera.distortion=[-0.3,0.1,0,0,0]",
    )
    cal.set_defaults(func=cmd_calibrate)

    frm = sub.add_parser(
        "frames",
        help="write the overhead camera's frames of a run as PNGs with the true poses",
        description="Run a level headless and write every frame of its overhead camera as "
        "a PNG, exactly as the vision sensor read it (noise, blur, rolling shutter, "
        "compression), with frames.csv giving each frame's capture time k / fps, delivery "
        "time, true pose, the estimate after it, and whether it was detected and valid.",
    )
    add_run_options(frm)
    frm.add_argument("--out", "-o", required=True, metavar="DIR", help="output folder")
    frm.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    frm.add_argument(
        "--format",
        choices=("png", "jpg"),
        default="png",
        help="frame files: png (lossless, default) or jpg (about 8x smaller)",
    )
    frm.add_argument(
        "--png-level",
        type=int,
        default=3,
        metavar="0-9",
        help="PNG compression level: 0 fastest/largest, 9 smallest (default 3)",
    )
    frm.add_argument(
        "--jpeg-quality", type=int, default=90, metavar="1-100", help="JPEG quality (default 90)"
    )
    frm.set_defaults(func=cmd_frames)

    from sandbox.cli.baseline import add_baseline_command
    from sandbox.cli.leaderboard import add_leaderboard_command
    from sandbox.cli.play import add_play_commands  # neither pygame nor the simulation yet
    from sandbox.cli.sweep import add_sweep_command

    add_play_commands(sub)  # type: ignore[arg-type]  # a Parser is an ArgumentParser
    add_sweep_command(sub)
    add_baseline_command(sub)
    add_leaderboard_command(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, dispatch, turn user errors into one line and exit code 2.

    SIGINT and SIGTERM end any command with exit code 130 and one line; the command
    keeps what finished (a run's log and summary, a sweep's or a comparison's rows).
    """
    parser = build_parser()
    try:
        with sigterm_as_interrupt():
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:  # --help (0) or a bad option (2), already printed
                return exc.code if isinstance(exc.code, int) else 2
            try:
                code: int = args.func(args)
            except SandboxError as exc:
                print(f"skidsteer: error: {exc}", file=sys.stderr)
                return 2
            except BrokenPipeError:  # pragma: no cover - `skidsteer schema | head`
                return 0
    except KeyboardInterrupt as exc:
        detail = f": {exc}" if str(exc) else ""
        print(f"skidsteer: interrupted{detail}", file=sys.stderr)
        return EXIT_INTERRUPTED
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
