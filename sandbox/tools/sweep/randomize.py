"""Seeded randomisation of a level, as ``--set`` overrides (``skidsteer sweep --randomize``).

Each option draws from its own stream, ``default_rng([seed, RANDOMIZE_SALT, option index])``,
so enabling one option does not change another's draws, and the same seed always gives the
same level (the options are listed in the ``sandbox.tools.sweep`` docstring).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from sandbox.world.errors import SweepError

if TYPE_CHECKING:  # numpy and the level schema load only when a sweep runs (CLI start-up)
    from sandbox.world.level import Level

RANDOMIZE_SALT = 0x5EED
"""Mixed into the randomisation seed so its streams differ from the run's own."""

RANDOMIZE_OPTIONS: dict[str, tuple[float, str]] = {
    "start_xy_m": (0.05, "Gaussian noise on the start x and y, std [m]"),
    "start_theta_deg": (10.0, "Gaussian noise on the start heading, std [deg]"),
    "mu_scale": (0.2, "mu_long and mu_lat scaled by one factor in [1 - S, 1 + S] [-]"),
    "stone_jitter_m": (0.02, "Gaussian noise on every stone's x and y, std [m]"),
}
"""Randomisation option: (default amount, meaning). The order fixes the stream index."""


def check_randomize(options: Mapping[str, float]) -> None:
    """Reject unknown randomisation names and negative amounts.

    Raises:
        SweepError: with the known names and a "did you mean".
    """
    import difflib

    for name, amount in options.items():
        if name not in RANDOMIZE_OPTIONS:
            close = difflib.get_close_matches(name, list(RANDOMIZE_OPTIONS), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SweepError(
                f"--randomize: unknown option {name!r}{hint} "
                f"(known: {', '.join(RANDOMIZE_OPTIONS)})"
            )
        if not (isinstance(amount, int | float) and math.isfinite(amount) and amount >= 0):
            raise SweepError(f"--randomize {name}: expected a number >= 0, got {amount!r}")
        if name == "mu_scale" and amount >= 1.0:
            raise SweepError(f"--randomize mu_scale: must be below 1, got {amount!r}")


def parse_randomize(items: Sequence[str]) -> dict[str, float]:
    """``--randomize`` arguments (``NAME=S`` or a bare ``NAME``, comma-separated) as a dict.

    >>> parse_randomize(["start_xy_m=0.1,mu_scale"])
    {'start_xy_m': 0.1, 'mu_scale': 0.2}
    """
    options: dict[str, float] = {}
    for item in items:
        for part in (p.strip() for p in item.split(",")):
            if not part:
                continue
            name, sep, value = part.partition("=")
            name = name.strip()
            if not sep:
                default = RANDOMIZE_OPTIONS.get(name)
                options[name] = default[0] if default else 0.0
                continue
            try:
                options[name] = float(value)
            except ValueError:
                raise SweepError(
                    f"--randomize {name}: expected a number, got {value.strip()!r}"
                ) from None
    check_randomize(options)
    return options


def randomize_overrides(level: Level, seed: int, options: Mapping[str, float]) -> list[str]:
    """The ``--set`` overrides that randomise ``level`` for ``seed`` (module docstring).

    Deterministic: the same level, seed and options always give the same overrides.

    >>> from sandbox.world.level import validate_level
    >>> lv = validate_level({"name": "d", "start": {"x_m": 1.0, "y_m": 1.0},
    ...     "trajectory": {"kind": "line", "start_m": [1.0, 1.0]}})
    >>> randomize_overrides(lv, 3, {"mu_scale": 0.1}) == randomize_overrides(lv, 3,
    ...     {"mu_scale": 0.1, "start_xy_m": 0.05})[-2:]
    True
    """
    import numpy as np

    check_randomize(options)
    width, height = level.arena.width_m, level.arena.height_m
    out: list[str] = []
    for index, name in enumerate(RANDOMIZE_OPTIONS):
        amount = options.get(name)
        if amount is None:
            continue
        rng = np.random.default_rng([seed, RANDOMIZE_SALT, index])
        if name == "start_xy_m":
            dx, dy = rng.normal(0.0, amount, 2) if amount > 0 else (0.0, 0.0)
            # kept clear of the walls by the footprint's half-diagonal, in any heading
            margin = 0.5 * math.hypot(level.robot.length_m, level.robot.width_m)
            if not level.arena.walls:
                margin = 0.0
            x = min(max(level.start.x_m + float(dx), margin), width - margin)
            y = min(max(level.start.y_m + float(dy), margin), height - margin)
            out += [f"start.x_m={x!r}", f"start.y_m={y!r}"]
        elif name == "start_theta_deg":
            d = float(rng.normal(0.0, amount)) if amount > 0 else 0.0
            out.append(f"start.theta_deg={level.start.theta_deg + d!r}")
        elif name == "mu_scale":
            factor = float(rng.uniform(1.0 - amount, 1.0 + amount))
            out += [
                f"robot.mu_long={level.robot.mu_long * factor!r}",
                f"robot.mu_lat={level.robot.mu_lat * factor!r}",
            ]
        elif name == "stone_jitter_m":
            for i, stone in enumerate(level.stones):
                dx, dy = rng.normal(0.0, amount, 2) if amount > 0 else (0.0, 0.0)
                x = min(max(stone.x_m + float(dx), 0.0), width)
                y = min(max(stone.y_m + float(dy), 0.0), height)
                out += [f"stones.{i}.x_m={x!r}", f"stones.{i}.y_m={y!r}"]
    return out


def apply_overrides(level: Level, overrides: Sequence[str], source: str = "<sweep>") -> Level:
    """``level`` with ``KEY=VALUE`` overrides applied and validated again."""
    from sandbox.world.level import apply_override, validate_level

    if not overrides:
        return level
    raw = level.model_dump(mode="json")
    for item in overrides:
        apply_override(raw, item, source=source)
    return validate_level(raw, source=source)


def randomized_level(
    level: Level, seed: int, options: Mapping[str, float]
) -> tuple[Level, list[str]]:
    """``level`` randomised for ``seed``, and the overrides that did it."""
    overrides = randomize_overrides(level, seed, options)
    return apply_overrides(level, overrides), overrides
