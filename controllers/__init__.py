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
CONTROLLERS.add(
    "icr-smc",
    "controllers.icr:IcrSmc",
    "first-strategy SMC on the unicycle point x_ICRv, identified-ICR wheel mapping, lag lead",
)


def make_controller(name: str, params: Mapping[str, Any] | None = None) -> Controller:
    """Build the controller ``name`` names with ``params``.

    ``name`` is a registered name, an installed plug-in (entry-point group
    ``skidsteer.controllers``), ``path/to/file.py:ClassName`` or
    ``package.module:ClassName`` (``sandbox.plugins``).

    Raises:
        UnknownNameError: an unknown plain name (with a "did you mean").
        PluginError: the file, module or class is missing or does not fit the interface,
            or constructing it raised.
        ParameterError: a parameter is unknown, has the wrong type or is out of range.
    """
    from sandbox.errors import SandboxError
    from sandbox.plugins import PluginError, resolve_controller

    cls = resolve_controller(name)
    try:
        return build_controller(name, cls, params or {})
    except SandboxError:
        raise
    except Exception as exc:  # a user's constructor may raise anything
        raise PluginError(
            f"controller {name!r}: constructing {cls.__name__} failed: "
            f"{type(exc).__name__}: {exc}"
        ) from None


__all__ = ["CONTROLLERS", "Controller", "Params", "controller_params", "make_controller"]
