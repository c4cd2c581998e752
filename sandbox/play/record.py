"""Play recordings: a session's inputs as JSON, enough to replay it bit for bit.

A recording holds everything a run depends on and nothing that it does not:

- the level, both its file path and its validated content (``Level.model_dump(mode="json")``),
  so a replay does not depend on the file still being there or unchanged, and the
  ``--set`` overrides that were applied to it (for the record; they are already part of
  the content);
- the backend, the seed and the duration [s];
- the controller active at the start, with its effective parameters;
- ``inputs``: what happened at every control step, in order. Each entry is one of

  - ``null``: the controller was asked for this step's command;
  - ``[left, right]``: the keyboard drove this step with these wheel speeds [rad/s];
  - ``{"controller": NAME, "params": {...}}``: the player switched controller (Tab)
    before the next step.

  A ``null`` whose controller raised (or returned a non-finite command) did not advance
  the simulation; it is kept so that the replay asks the controller again and so
  reproduces its state. A reset (R) starts a new recording.

- ``control_steps`` and ``log_sha256``: the length and digest of the log the session
  produced (:func:`log_digest`), so a replay can check that it reproduced it exactly.

The file is strict: unknown keys are rejected at every depth (``RecordError``).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from sandbox.sim.log import RunLog
from sandbox.world.errors import SandboxError
from sandbox.world.level import Level, level_error_from_validation

FORMAT: Literal["skidsteer-play-record"] = "skidsteer-play-record"
VERSION: Literal[1] = 1


class RecordError(SandboxError):
    """A recording file is missing, unreadable or invalid."""


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class ControllerSwitch(_Model):
    """The player switched to another controller before the next control step."""

    controller: str = Field(description="Registered controller name.")
    params: dict[str, Any] = Field(
        default_factory=dict, description="The controller's effective parameters."
    )


Input = ControllerSwitch | tuple[float, float] | None
"""One entry of ``Recording.inputs``: a switch, a keyboard step [rad/s], a controller step."""


class Recording(_Model):
    """A play session's inputs (the JSON file written by ``skidsteer play --record``)."""

    format: Literal["skidsteer-play-record"] = Field(FORMAT, description="File kind.")
    version: Literal[1] = Field(VERSION, description="Format version.")
    level_file: str | None = Field(None, description="The level file that was played.")
    level: dict[str, Any] = Field(description="The validated level content.")
    overrides: list[str] = Field(
        default_factory=list, description="The --set KEY=VALUE overrides, already applied."
    )
    backend: str = Field(description="Backend name.")
    seed: int = Field(ge=0, description="The run's seed.")
    duration_s: float = Field(gt=0, description="Run length [s].")
    controller: str = Field(description="The controller active at the start.")
    controller_params: dict[str, Any] = Field(
        default_factory=dict, description="Its effective parameters."
    )
    manual: bool = Field(False, description="Played as a game (--manual).")
    inputs: list[Input] = Field(default_factory=list, description="Per-step inputs, in order.")
    control_steps: int | None = Field(None, ge=0, description="Steps in the session's log.")
    log_sha256: str | None = Field(None, description="log_digest() of the session's log.")

    def validated_level(self) -> Level:
        """The level content as a :class:`~sandbox.world.level.Level`.

        Raises:
            RecordError: the content does not validate (as a level error's message).
        """
        try:
            return Level.model_validate(self.level)
        except ValidationError as exc:
            problem = level_error_from_validation(exc, "level in the recording")
            raise RecordError(str(problem)) from None

    def save(self, path: Path) -> Path:
        """Write the recording as JSON (floats in full precision) and return ``path``."""
        path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(self.model_dump(mode="json"), separators=(",", ":"))
        path.write_text(text + "\n", encoding="utf-8")
        return path


def load_recording(path: Path) -> Recording:
    """Read and validate a recording file.

    Raises:
        RecordError: the file is missing, not JSON, or not a valid recording.
    """
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RecordError(f"{path}: no such recording") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordError(f"{path}: cannot read: {exc}") from None
    except json.JSONDecodeError as exc:
        raise RecordError(f"{path}: invalid JSON: {exc}") from None
    try:
        return Recording.model_validate(data)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        loc = ".".join(str(p) for p in first["loc"])
        problem = "unknown key" if first["type"] == "extra_forbidden" else first["msg"]
        raise RecordError(f"{path}: {loc}: {problem}") from None


def log_digest(log: RunLog) -> str:
    """SHA-256 of a log's numeric rows (their float64 bytes) and its driver column.

    Two logs have the same digest exactly when they are equal bit for bit.
    """
    digest = hashlib.sha256(log.array().tobytes())
    digest.update("\n".join(log.drivers).encode())
    return digest.hexdigest()
