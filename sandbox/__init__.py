"""skidsteer: a pymunk sandbox for trajectory tracking on skid-steering robots.

The package is laid out by stage, the imports running one way from the ground up:

- :mod:`sandbox.world`: levels, the robot, reference trajectories, value types;
- :mod:`sandbox.backends`: the physics (pymunk) and kinematic backends;
- :mod:`sandbox.sensing`: the pose sensors (truth, the overhead camera);
- :mod:`sandbox.sim`: the simulation loop, drive, log, metrics and the runner;
- :mod:`sandbox.outputs`: plots, videos, comparisons;
- :mod:`sandbox.tools`: ICR identification, batch physics, sweeps;
- :mod:`sandbox.cli`, :mod:`sandbox.play`, :mod:`sandbox.gym`: applications on top.

The names most scripts need are importable from here (loaded on first use)::

    from sandbox import load_level, run_level
"""

from __future__ import annotations

import importlib
from typing import Any

_API = {
    "load_level": "sandbox.world.level",
    "Level": "sandbox.world.level",
    "RobotSpec": "sandbox.world.robot",
    "run_level": "sandbox.sim.runner",
    "RunResult": "sandbox.sim.runner",
}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    """Import the public names on first use, so ``import sandbox`` stays light."""
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'sandbox' has no attribute {name!r}")
