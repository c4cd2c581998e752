"""Loading a level: TOML, ``--set`` overrides, validation with errors that name the key."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import (
    ValidationError,
)

from sandbox.world.errors import FieldCheckError, LevelError
from sandbox.world.level.schema import (
    Level,
    _format_loc,
)
from sandbox.world.robot import RobotSpec
from sandbox.world.strict import raw_problem


def load_level(path: str | Path, overrides: Sequence[str] = ()) -> Level:
    """Read, override and validate a level file.

    Args:
        path: the TOML level file.
        overrides: ``KEY=VALUE`` strings; KEY is a dotted path (``robot.mass_kg``, list
            items by index: ``stones.0.x_m``), VALUE is a TOML value (a bare word that is
            not valid TOML is taken as a string).

    Raises:
        LevelError: the file is missing or unreadable, or a field is invalid; the message
            names the file, the key path and what was expected.
    """
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise LevelError(str(path), "", "no such level file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise LevelError(str(path), "", f"cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise LevelError(str(path), "", f"invalid TOML: {exc}") from None
    for item in overrides:
        apply_override(raw, item, source=str(path))
    level = validate_level(raw, source=str(path))
    calibration = level.sensor.camera.calibration
    if calibration not in ("auto", "none") and not Path(calibration).is_absolute():
        resolved = str(path.parent / calibration)
        camera = level.sensor.camera.model_copy(update={"calibration": resolved})
        level = level.model_copy(
            update={"sensor": level.sensor.model_copy(update={"camera": camera})}
        )
    calibration_file = Path(level.sensor.camera.calibration)
    if (
        level.sensor.kind == "vision"
        and calibration not in ("auto", "none")
        and not calibration_file.is_file()
    ):
        raise LevelError(
            str(path),
            "sensor.camera.calibration",
            f"no calibration file {str(calibration_file)!r} "
            '(make one with `skidsteer calibrate`, or use "auto" or "none")',
        )
    return level


def default_level(overrides: Sequence[str] = (), robot: RobotSpec | None = None) -> Level:
    """A level of defaults only: the robot at rest in the middle of the paper's testbed.

    For commands that need a robot and an arena but no course (``identify``,
    ``calibrate`` without a level). ``overrides`` are ``--set`` items.
    """
    raw: dict[str, Any] = {
        "name": "default",
        "start": {"x_m": 1.2, "y_m": 1.35},
        "trajectory": {"kind": "line", "start_m": [1.2, 1.35]},
    }
    if robot is not None:
        raw["robot"] = robot.model_dump()
    for item in overrides:
        apply_override(raw, item, source="--set")
    return validate_level(raw, source="--set")


def validate_level(raw: Mapping[str, Any], source: str = "<level>") -> Level:
    """Validate a level given as a plain mapping (as parsed from TOML)."""
    problem = raw_problem(Level, raw)
    if problem is not None:
        raise LevelError(source, *problem)
    try:
        return Level.model_validate(raw)
    except ValidationError as exc:
        raise level_error_from_validation(exc, source) from None


def level_error_from_validation(exc: ValidationError, source: str) -> LevelError:
    """The first error of a pydantic ``ValidationError``, as a one-line ``LevelError``."""
    errors = exc.errors(include_url=False)
    first = errors[0]
    loc = _format_loc(first["loc"])
    message = first["msg"]
    if first["type"] == "extra_forbidden":
        message = "unknown key"
    elif first["type"] == "missing":
        message = "missing required field"
    elif first["type"] == "value_error":
        cause = first.get("ctx", {}).get("error")
        message = str(cause) if cause is not None else message.removeprefix("Value error, ")
        if isinstance(cause, FieldCheckError):
            loc = f"{loc}.{cause.key}" if loc else cause.key
    elif "input" in first and not isinstance(first["input"], dict):
        message = f"{message} (got {first['input']!r})"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return LevelError(source, loc, message + more)


def parse_value(text: str) -> Any:
    """Parse a ``--set`` value as TOML; a bare word that is not TOML is a string.

    >>> parse_value("0.02"), parse_value("true"), parse_value("[1, 2]"), parse_value("line")
    (0.02, True, [1, 2], 'line')
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(raw: dict[str, Any], item: str, source: str = "<level>") -> None:
    """Apply one ``KEY=VALUE`` override to a raw level mapping in place."""
    key, sep, value = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise LevelError(source, item, "an override must look like KEY=VALUE")
    parts = key.split(".")
    node: Any = raw
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise LevelError(source, where, f"expected an index below {len(node)}")
            index = int(part)
            if last:
                node[index] = parse_value(value)
            else:
                node = node[index]
        elif isinstance(node, dict):
            if last:
                node[part] = parse_value(value)
            else:
                node = node.setdefault(part, {})
        else:
            raise LevelError(source, where, "cannot set a key inside a plain value")
