"""Errors that users see as one clear line (the CLI prints them without a traceback)."""

from __future__ import annotations


class SandboxError(Exception):
    """Base class for errors caused by user input; the CLI exits with code 2."""


class LevelError(SandboxError):
    """A level file (or an override of it) is invalid.

    Attributes:
        source: the file, or ``<level>``.
        key: the dotted key path of the offending field ('' for the whole file).
        problem: what was expected.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {problem}")


class FieldCheckError(ValueError):
    """A cross-field check of a level model failed at ``key``.

    ``key`` is a dotted path relative to the model; the level loader reports it as that
    key's ``LevelError``.
    """

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(problem)
        self.key = key


class UnknownNameError(SandboxError, KeyError):
    """A registry was asked for a name it does not know."""

    def __init__(self, kind: str, name: str, known: list[str]) -> None:
        import difflib

        self.name = name
        self.known = known
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        super().__init__(f"unknown {kind} {name!r}{hint} (known: {', '.join(sorted(known))})")

    def __str__(self) -> str:
        return str(self.args[0])


class ParameterError(SandboxError):
    """A controller parameter is unknown or out of range."""


class SweepError(SandboxError):
    """A sweep's configuration is invalid (``sandbox.tools.sweep``)."""
