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
CONTROLLERS.add(
    "smc1",
    "controllers.smc1:Smc1",
    "first-strategy sliding mode (unicycle), exact law of ERRATA 2 with gain k0",
)
CONTROLLERS.add(
    "smc1-paper",
    "controllers.smc1:Smc1Paper",
    "first-strategy sliding mode with eq. (12) exactly as printed (for reproduction)",
)
CONTROLLERS.add(
    "smc2",
    "controllers.smc2:Smc2",
    "second-strategy sliding mode with sway (u, v, r), eq. (13)-(16)",
)
CONTROLLERS.add(
    "kanayama",
    "controllers.kanayama:Kanayama",
    "Kanayama et al. 1990 Lyapunov tracking law: the classic unicycle baseline",
)


def make_controller(name: str, params: Mapping[str, Any] | None = None) -> Controller:
    """Build the controller registered as ``name`` with ``params``."""
    return build_controller(name, CONTROLLERS.get(name), params or {})


__all__ = ["CONTROLLERS", "Controller", "Params", "controller_params", "make_controller"]
