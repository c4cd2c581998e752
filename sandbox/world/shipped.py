"""The shipped levels and how a level argument (a path or a name) becomes a file."""

from __future__ import annotations

import contextlib
from pathlib import Path

from sandbox.world.errors import LevelError

SOURCE_LEVELS = Path(__file__).resolve().parent.parent.parent / "levels"
"""The repository's ``levels/`` (the source of truth), in a source checkout."""

PACKAGED_LEVELS = Path(__file__).resolve().parent.parent / "levels"
"""The copy of ``levels/`` that an installed wheel carries as ``sandbox/levels``."""


def level_dirs() -> list[Path]:
    """Where level names are looked up: ./levels, the checkout's or the wheel's levels/.

    Paths are relative to the working directory where they can be, so that summaries
    and comparison files name ``levels/x.toml`` rather than a machine's absolute path.
    """
    unique: list[Path] = []
    for d in (Path("levels"), SOURCE_LEVELS, PACKAGED_LEVELS):
        if not d.is_dir() or any(d.resolve() == u.resolve() for u in unique):
            continue
        with contextlib.suppress(ValueError):  # outside the working directory: absolute
            d = d.resolve().relative_to(Path.cwd().resolve())
        unique.append(d)
    return unique


def shipped_levels() -> list[Path]:
    """Every level file in the level folders, sorted by name."""
    found: dict[str, Path] = {}
    for d in level_dirs():
        for path in sorted(d.glob("*.toml")):
            found.setdefault(path.stem, path)
    return [found[name] for name in sorted(found)]


def resolve_level(arg: str) -> Path:
    """A level argument as a file: a path, or the name of a shipped level."""
    path = Path(arg)
    if path.is_file():
        return path
    for d in level_dirs():
        candidate = d / f"{arg.removesuffix('.toml')}.toml"
        if candidate.is_file():
            return candidate
    names = ", ".join(p.stem for p in shipped_levels())
    raise LevelError(arg, "", f"no such level file or shipped level (shipped: {names})")
