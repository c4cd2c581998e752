"""Controllers and their registry.

``CONTROLLERS`` maps a name to a controller class (lazily imported). ``make_controller``
builds one from a name and a parameter mapping; unknown names raise with the known ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from controllers.base import Controller, Params, build_controller, controller_params
from sandbox.registry import Registry

CONTROLLERS: Registry[type[Any]] = Registry("controller")
CONTROLLERS.add(
    "feedforward",
    "controllers.feedforward:Feedforward",
    "reference velocities only (u_d, r_d), no feedback: the open-loop baseline",
)


def make_controller(name: str, params: Mapping[str, Any] | None = None) -> Controller:
    """Build the controller registered as ``name`` with ``params``."""
    return build_controller(name, CONTROLLERS.get(name), params or {})


__all__ = ["CONTROLLERS", "Controller", "Params", "controller_params", "make_controller"]
