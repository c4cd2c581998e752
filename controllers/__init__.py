"""Controllers and their registry.

``CONTROLLERS`` maps a name to a controller class (lazily imported). ``make_controller``
builds one from a name and a parameter mapping; unknown names raise with the known ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from controllers.base import Controller, Params, build_controller, controller_params
from controllers.plugins import PluginError, resolve_controller
from controllers.registry import CONTROLLERS
from sandbox.world.errors import SandboxError


def make_controller(name: str, params: Mapping[str, Any] | None = None) -> Controller:
    """Build the controller ``name`` names with ``params``.

    ``name`` is a registered name, an installed plug-in (entry-point group
    ``skidsteer.controllers``), ``path/to/file.py:ClassName`` or
    ``package.module:ClassName`` (``controllers.plugins``).

    Raises:
        UnknownNameError: an unknown plain name (with a "did you mean").
        PluginError: the file, module or class is missing or does not fit the interface,
            or constructing it raised.
        ParameterError: a parameter is unknown, has the wrong type or is out of range.
    """
    cls = resolve_controller(name)
    try:
        return build_controller(name, cls, params or {})
    except SandboxError:
        raise
    except Exception as exc:  # a user's constructor may raise anything
        raise PluginError(
            f"controller {name!r}: constructing {cls.__name__} failed: {type(exc).__name__}: {exc}"
        ) from None


__all__ = ["CONTROLLERS", "Controller", "Params", "controller_params", "make_controller"]
