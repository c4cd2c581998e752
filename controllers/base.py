"""The controller interface: one small protocol, parameters as pydantic models.

A controller is built from its parameters, reset with the robot's spec and a seeded
random generator at the start of a run, and then called at the control rate with an
:class:`~sandbox.world.types.Observation`. It returns a command: a
:class:`~sandbox.world.types.TwistCommand` (u, v, r), which the runner maps to wheels by the
paper's eq. (18)-(19) with curvature-keeping saturation, or
:class:`~sandbox.world.types.WheelSpeeds` directly [rad/s].

Parameters: a controller class may declare ``Params``, a frozen pydantic model whose
fields (with defaults and bounds) are the controller's tunable parameters; it is then
constructed as ``Cls(params)``. A class without ``Params`` is constructed as ``Cls()``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from sandbox.world.errors import ParameterError
from sandbox.world.robot import RobotSpec
from sandbox.world.strict import raw_problem
from sandbox.world.types import Command, Observation


@runtime_checkable
class Controller(Protocol):
    """A trajectory-tracking controller."""

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Start a run: ``spec`` is the robot, ``rng`` the controller's own random stream."""
        ...

    def control(self, obs: Observation) -> Command:
        """The command for this control step."""
        ...


class Params(BaseModel):
    """Base class for controller parameters: frozen, unknown names rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid")


def build_controller(name: str, cls: type[Any], params: Mapping[str, Any]) -> Controller:
    """Construct controller class ``cls`` (registered as ``name``) from a parameter mapping.

    Raises:
        ParameterError: a parameter is unknown, has the wrong type or is out of range.
    """
    model: type[BaseModel] | None = getattr(cls, "Params", None)
    if model is None:
        if params:
            raise ParameterError(
                f"controller {name!r}: takes no parameters (got {', '.join(params)})"
            )
        controller: Controller = cls()
    else:
        found = raw_problem(model, params)
        if found is not None:
            raise ParameterError(f"controller {name!r}: parameter {found[0]!r}: {found[1]}")
        try:
            controller = cls(model.model_validate(dict(params)))
        except ValidationError as exc:
            first = exc.errors(include_url=False)[0]
            key = ".".join(str(p) for p in first["loc"])
            if first["type"] == "extra_forbidden":
                known = ", ".join(model.model_fields)
                problem = f"unknown parameter (known: {known})"
            else:
                problem = f"{first['msg']} (got {first.get('input')!r})"
            raise ParameterError(f"controller {name!r}: parameter {key!r}: {problem}") from None
    return controller


def resolved_params(cls: type[Any], params: Mapping[str, Any]) -> dict[str, Any]:
    """Every parameter of controller class ``cls`` built from ``params`` (defaults filled).

    Taken from the class's ``Params`` model, so the summary records them wherever the
    controller keeps them; a class without ``Params`` has none (``{}``).
    """
    model: type[BaseModel] | None = getattr(cls, "Params", None)
    if model is None:
        return {}
    return model.model_validate(dict(params)).model_dump(mode="json")


def controller_params(controller: object) -> dict[str, Any]:
    """The parameters a controller was built with, for ``summary.json``."""
    params = getattr(controller, "params", None)
    return params.model_dump() if isinstance(params, BaseModel) else {}
