"""Checks on raw (parsed TOML or command-line) values that pydantic's lax mode lets by.

pydantic reads ``true`` as ``1.0`` for a float field and lets ``inf`` through bounds such
as ``gt=0``. Level files and controller parameters are data a user typed, so a boolean
where a number is expected, or a non-finite number anywhere, is an error.
"""

from __future__ import annotations

import math
import types
import typing
from collections.abc import Iterator, Mapping
from typing import Any

from pydantic import BaseModel


def _annotation_args(annotation: Any) -> Iterator[Any]:
    """``annotation`` and every type nested in it (unions, lists, tuples, Annotated)."""
    yield annotation
    for arg in typing.get_args(annotation):
        yield from _annotation_args(arg)


def _allows_bool(annotation: Any) -> bool:
    return any(a is bool or a is Any for a in _annotation_args(annotation))


def _models(annotation: Any) -> list[type[BaseModel]]:
    return [
        a
        for a in _annotation_args(annotation)
        if isinstance(a, type)
        and not isinstance(a, types.GenericAlias)
        and issubclass(a, BaseModel)
    ]


def _pick_model(models: list[type[BaseModel]], value: Mapping[str, Any]) -> type[BaseModel] | None:
    """The model a mapping is for: the only one, or the one whose ``kind`` matches."""
    if len(models) == 1:
        return models[0]
    for model in models:
        kind = model.model_fields.get("kind")
        if kind is not None and value.get("kind") in typing.get_args(kind.annotation):
            return model
    return None


def _join(prefix: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{prefix}[{key}]"
    return f"{prefix}.{key}" if prefix else key


def nonfinite_problem(value: Any, path: str = "") -> tuple[str, str] | None:
    """The first non-finite float in ``value`` (at any depth): (key path, problem)."""
    if isinstance(value, float) and not math.isfinite(value):
        return path, f"expected a finite number (got {value!r})"
    if isinstance(value, Mapping):
        for key, item in value.items():
            found = nonfinite_problem(item, _join(path, str(key)))
            if found:
                return found
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            found = nonfinite_problem(item, _join(path, i))
            if found:
                return found
    return None


def bool_problem(
    model: type[BaseModel], data: Mapping[str, Any], path: str = ""
) -> tuple[str, str] | None:
    """The first boolean given for a field of ``model`` that takes no boolean."""
    for key, value in data.items():
        field = model.model_fields.get(str(key))
        if field is None:
            continue  # an unknown key: pydantic names it
        where = _join(path, str(key))
        found = _value_bool_problem(field.annotation, value, where)
        if found:
            return found
    return None


def _value_bool_problem(annotation: Any, value: Any, where: str) -> tuple[str, str] | None:
    if isinstance(value, bool):
        if _allows_bool(annotation):
            return None
        return where, f"expected a number or text, not a boolean (got {str(value).lower()})"
    if isinstance(value, Mapping):
        model = _pick_model(_models(annotation), value)
        return bool_problem(model, value, where) if model is not None else None
    if isinstance(value, list | tuple):
        for i, item in enumerate(value):
            found = _value_bool_problem(annotation, item, _join(where, i))
            if found:
                return found
    return None


def raw_problem(model: type[BaseModel], data: Mapping[str, Any]) -> tuple[str, str] | None:
    """A non-finite number or a misplaced boolean in ``data`` (for ``model``), or None.

    >>> from sandbox.world.robot import RobotSpec
    >>> raw_problem(RobotSpec, {"mass_kg": True})
    ('mass_kg', 'expected a number or text, not a boolean (got true)')
    >>> raw_problem(RobotSpec, {"mass_kg": float("inf")})
    ('mass_kg', 'expected a finite number (got inf)')
    """
    return nonfinite_problem(data) or bool_problem(model, data)
