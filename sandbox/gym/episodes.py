"""What an episode's seed randomises, and the level arguments the environments take.

By default ``reset(seed=s)`` draws, from ``s`` alone, what varies between real runs of a
level (``DEFAULT_RANDOMIZE``, the randomisation of ``skidsteer sweep --randomize``):

- the start pose: Gaussian noise of 5 cm on x and y and 10 deg on the heading;
- the friction: mu_long and mu_lat scaled by one factor drawn in [0.8, 1.2];
- the stones: Gaussian noise of 2 cm on every stone's position.

Each option draws from its own stream (``sandbox.tools.sweep.randomize``), so the same
level and seed always give the same episode, on either backend. ``randomize=None`` (or
``{}``) fixes the episode: the level exactly as written, the seed then only seeds the
sensor's noise. A mapping picks the options and their amounts.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from sandbox.tools.sweep.randomize import RANDOMIZE_OPTIONS, check_randomize, randomized_level
from sandbox.world.level import Level, load_level

DEFAULT_RANDOMIZE: Mapping[str, float] = {
    name: amount for name, (amount, _meaning) in RANDOMIZE_OPTIONS.items()
}
"""The default randomisation: every option at its default amount (module docstring)."""

LevelArg = str | Path | Level
"""A ``Level``, a level file, or a shipped level's name."""


def resolve_level_arg(level: LevelArg, overrides: Sequence[str] = ()) -> Level:
    """A level given as a ``Level``, a file or a shipped level's name, with overrides."""
    if isinstance(level, Level):
        if not overrides:
            return level
        from sandbox.world.level import apply_override, validate_level

        raw = level.model_dump(mode="json")
        for item in overrides:
            apply_override(raw, item)
        return validate_level(raw)
    from sandbox.world.shipped import resolve_level

    return load_level(resolve_level(str(level)), list(overrides))


def randomize_options(randomize: Mapping[str, float] | None) -> dict[str, float]:
    """The checked randomisation options (None: none)."""
    options = dict(randomize or {})
    if options:
        check_randomize(options)
    return options


def episode_level(base: Level, seed: int, options: Mapping[str, float]) -> Level:
    """The level of the episode with ``seed``: ``base`` randomised by ``options``."""
    if not options:
        return base
    return randomized_level(base, seed, options)[0]
