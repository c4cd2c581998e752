"""Options and helpers every command shares: level lookup, --param parsing, the summary print.

The subcommands (``run``, ``frames``, ``play``, ``sweep``, ...) import these from here, so no
command module imports another.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from sandbox.world.errors import SandboxError
from sandbox.world.limits import MAX_SEED


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (and exit code 2)."""

    def error(self, message: str) -> Any:
        """Print ``message`` as one line naming the option, then exit with code 2."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def int_at_least(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``minimum`` (and <= ``maximum``)."""

    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            upper = f" and at most {maximum}" if maximum is not None else ""
            raise argparse.ArgumentTypeError(
                f"expected an integer of at least {minimum}{upper}, got {text!r}"
            )
        return value

    return parse


seed_type = int_at_least(0, MAX_SEED)
"""``--seed``-like options: 0 .. 2**63 - 1."""


def positive_float(text: str) -> float:
    """An argparse ``type``: a positive, finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return value


def parse_params(items: Sequence[str]) -> dict[str, Any]:
    """``--param NAME=VALUE`` items as a dict; values parsed as TOML (bare words: strings)."""
    from sandbox.world.level import parse_value

    params: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SandboxError(f"--param {item!r}: expected NAME=VALUE")
        params[key.strip()] = parse_value(value.strip())
    return params


def print_summary(summary: dict[str, Any], out: Path) -> None:
    """A short human-readable account of a run."""

    def cm(key: str) -> str:
        value = summary.get(key)
        return "n/a" if value is None else f"{100 * value:.2f} cm"

    settle = summary.get("settle_time_s")
    rms_heading = summary.get("rms_heading_error_rad")
    lines = [
        f"level {summary['level']}  controller {summary['controller']}  "
        f"backend {summary['backend']}  seed {summary['seed']}",
        f"  simulated {summary['simulated_s']:.2f} s in {summary['wall_time_s']:.2f} s "
        f"({summary['physics_steps']} physics steps, "
        f"{(summary['physics_steps_per_s'] or 0):,.0f} steps/s)",
        f"  position error: max {cm('max_position_error_m')}, rms {cm('rms_position_error_m')}, "
        f"max after settle {cm('max_position_error_after_settle_m')}, "
        f"final {cm('final_position_error_m')}",
        "  heading error rms "
        + ("n/a" if rms_heading is None else f"{rms_heading:.4f} rad")
        + "  settle time "
        + ("never" if settle is None else f"{settle:.2f} s"),
    ]
    for name, c in summary["criteria"].items():
        value = "n/a" if c["value"] is None else f"{c['value']:.4g}"
        verdict = "ok  " if c["passed"] else "FAIL"
        lines.append(f"  {verdict} {name} = {value} (limit {c['limit']:g})")
    lines.append(("PASSED" if summary["passed"] else "FAILED") + f"  -> {out}")
    print("\n".join(lines))


def add_run_options(parser: argparse.ArgumentParser, level_optional: bool = False) -> None:
    """LEVEL and the options of every command that runs one level (run, frames, play)."""
    parser.add_argument(
        "level",
        nargs="?" if level_optional else None,
        help="a level file, or the name of a shipped level",
    )
    parser.add_argument(
        "--controller",
        "-c",
        help="controller (default: the level's): a "
        "registered name, path/to/file.py:Class or package.module:Class",
    )
    parser.add_argument(
        "--param", "-p", action="append", metavar="NAME=VALUE", help="controller parameter"
    )
    parser.add_argument("--backend", "-b", default="physics", help="physics (default) or kinematic")
    parser.add_argument(
        "--seed", type=seed_type, help="random seed, 0 .. 2**63-1 (default: the level's)"
    )
    parser.add_argument("--duration", type=positive_float, metavar="S", help="run length [s]")
    parser.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a level field by dotted path, e.g. robot.com_offset_x_m=0.02",
    )


def level_or_default(arg: str | None, overrides: Sequence[str]) -> Any:
    """The level ``arg`` names, or (no argument) the default level, with ``--set`` items."""
    from sandbox.world.level import default_level, load_level
    from sandbox.world.shipped import resolve_level

    if arg:
        return load_level(resolve_level(arg), overrides)
    return default_level(overrides)
