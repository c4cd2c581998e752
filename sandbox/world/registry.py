"""A small registry of named plug-ins that fails loudly.

Registering a name twice raises; asking for an unknown name raises ``UnknownNameError``
with the known names and a "did you mean". Entries may be objects or lazy
``"package.module:attribute"`` strings, resolved on first use (as Gymnasium does).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

from sandbox.world.errors import UnknownNameError

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Entry(Generic[T]):
    """One registered plug-in."""

    name: str
    target: T | str
    description: str


class Registry(Generic[T]):
    """Named plug-ins of one kind (``kind`` is used in error messages)."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, Entry[T]] = {}

    def add(self, name: str, target: T | str, description: str) -> None:
        """Register ``target`` (an object or a lazy ``"module:attr"`` string) as ``name``."""
        if name in self._entries:
            raise ValueError(f"{self.kind} {name!r} is already registered")
        self._entries[name] = Entry(name, target, description)

    def register(self, name: str, description: str = ""):  # type: ignore[no-untyped-def]
        """Decorator form of :meth:`add`; the description defaults to the docstring's first line."""

        def decorate(target: T) -> T:
            doc = description or (getattr(target, "__doc__", None) or "").strip().split("\n")[0]
            self.add(name, target, doc)
            return target

        return decorate

    def get(self, name: str) -> T:
        """The plug-in registered as ``name``; unknown names raise ``UnknownNameError``."""
        try:
            entry = self._entries[name]
        except KeyError:
            raise UnknownNameError(self.kind, name, list(self._entries)) from None
        if isinstance(entry.target, str):
            module, _, attr = entry.target.partition(":")
            resolved: T = getattr(importlib.import_module(module), attr)
            self._entries[name] = Entry(name, resolved, entry.description)
            return resolved
        return entry.target

    def describe(self) -> dict[str, str]:
        """Name to one-line description, sorted by name."""
        return {name: self._entries[name].description for name in sorted(self._entries)}

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(sorted(self._entries))
