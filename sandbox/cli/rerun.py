"""``skidsteer run --from DIR/summary.json``: what a rerun takes from a run's summary.

A summary records the resolved level (after every ``--set``, as ``level_resolved``),
the overrides, the controller spec and every parameter, backend, seed and run length
(``sandbox.sim.runner``); rerunning with them gives the same log, bit for bit.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sandbox.world.errors import SandboxError

REQUIRED = (
    "level_resolved",
    "controller_spec",
    "controller_params",
    "backend",
    "seed",
    "duration_s",
)
"""The summary keys a rerun needs."""


@dataclass(frozen=True)
class Rerun:
    """The settings of a recorded run."""

    level: Any
    level_file: str
    controller: str
    params: dict[str, Any]
    backend: str
    seed: int
    duration_s: float
    overrides: list[str]


def rerun_from(args: argparse.Namespace) -> Rerun:
    """The settings ``run --from SUMMARY`` reruns, read from ``args.from_summary``.

    Raises:
        SandboxError: LEVEL or a setting was given too, the file cannot be read, or it
            is not a summary written by ``skidsteer run`` (one line naming the key).
    """
    from sandbox.world.level import validate_level

    source = str(args.from_summary)
    given = [
        f"--{name}"
        for name in ("set", "param", "controller", "seed", "duration")
        if getattr(args, name, None)
    ]
    if args.level or given:
        extra = ", ".join(([args.level] if args.level else []) + given)
        raise SandboxError(
            f"--from {source}: takes the level and its settings from the summary; drop {extra}"
        )
    try:
        data = json.loads(Path(source).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SandboxError(f"--from {source}: cannot read: {exc}") from None
    except json.JSONDecodeError as exc:
        raise SandboxError(f"--from {source}: not JSON: {exc}") from None
    missing = [k for k in REQUIRED if not isinstance(data, dict) or k not in data]
    if missing:
        raise SandboxError(
            f"--from {source}: {', '.join(missing)}: missing (a summary.json "
            "written by `skidsteer run` is expected)"
        )
    if not isinstance(data["controller_spec"], str) or not isinstance(
        data["controller_params"], dict
    ):
        raise SandboxError(
            f"--from {source}: controller_spec: expected a controller spec "
            "and a table of parameters"
        )
    if not isinstance(data["level_resolved"], dict):
        raise SandboxError(f"--from {source}: level_resolved: expected a table")
    level = validate_level(data["level_resolved"], source=f"{source}: level_resolved")
    return Rerun(
        level,
        data.get("level_file") or source,
        data["controller_spec"],
        data["controller_params"],
        data["backend"],
        data["seed"],
        data["duration_s"],
        list(data.get("overrides") or []),
    )
