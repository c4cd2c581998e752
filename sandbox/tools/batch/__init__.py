"""Batch physics: many robots of the ``physics`` backend, each in its own world, at once.

- :mod:`~sandbox.tools.batch.world`: one robot's world (its own pymunk space);
- :mod:`~sandbox.tools.batch.friction`: the track friction of every robot with numpy;
- :mod:`~sandbox.tools.batch.physics`: :class:`BatchPhysics`, which steps them together;
- :mod:`~sandbox.tools.batch.closed_loop`: :func:`run_batch`, a controller on every robot.

A short example, two robots of different seeds driven open loop::

    from sandbox.tools.batch import BatchPhysics
    from sandbox.tools.sweep import randomized_level
    from sandbox.world.level import load_level

    base = load_level("levels/paper-circle.toml")
    levels = [randomized_level(base, seed, {"start_xy_m": 0.05})[0] for seed in (0, 1)]
    batch = BatchPhysics(levels)
    batch.advance([4.0, 4.0], [5.0, 5.0], steps=500)  # wheel commands [rad/s], 1 s
    print(batch.poses())  # (2, 3): x [m], y [m], theta [rad]
"""

from sandbox.tools.batch.closed_loop import run_batch
from sandbox.tools.batch.physics import BatchPhysics, RobotView, check_compatible

__all__ = ["BatchPhysics", "RobotView", "check_compatible", "run_batch"]
