"""The environment's reward: bounded per step in [0, 1], so ending an episode never pays.

Per control step, with the errors of the robot's *true* pose to the reference (eq. (6)),
d = sqrt(e1^2 + e2^2) the position error and a the normalised wheel commands::

    tracking = tol(d) * ((1 - w_head) + w_head * (1 + cos e3) / 2) * (1 - w_effort * |a|^2 / 2)
    reward = w_alive + (1 - w_alive) * tracking

    tol(d) = 1 / (1 + k (d / margin)^2),   k = 1 / value_at_margin - 1

``tol`` is a tolerance function with a long tail in the style of dm_control's
``rewards.tolerance`` (sigmoid ``"reciprocal"`` squared): 1 on the reference,
``value_at_margin`` at ``margin`` and still informative far away (a robot 0.6 m off gets
0.003 per step, which keeps a gradient towards the path). Every factor lies in [0, 1], so
the reward does. ``w_alive`` is the share every step of a running episode earns, however
far off it is.

Why it cannot be gamed: a terminated episode (a collision, or leaving an open arena) gets
0 on its last step and nothing after, while every step of any continuation is worth at
least ``w_alive``: ending early forfeits at least ``w_alive`` per step left, so it is never
better than going on in the same way. A robot that stands still collects less than one
that tracks, because the reference moves away from it; a test checks on every shipped
level that driving into the nearest wall earns less than standing still, which earns
less than the ``smc1`` controller run through the environment.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Num = TypeVar("Num", float, FloatArray)
"""One value (one environment) or an array (one value per robot of a vector env)."""

REWARD_RANGE = (0.0, 1.0)
"""Bounds of the reward of one step [-]."""


@dataclass(frozen=True, slots=True)
class RewardWeights:
    """Shape of the reward (module docstring); every weight lies in [0, 1].

    Attributes:
        margin_m: position error that earns ``value_at_margin`` [m].
        value_at_margin: tolerance at ``margin_m`` [-], in (0, 1).
        heading: share of the reward that needs the heading right (1 + cos e3) / 2 [-].
        effort: largest share lost to the wheel commands, at full speed on both [-].
        alive: share of the reward every step of a running episode earns [-].
    """

    margin_m: float = 0.1
    value_at_margin: float = 0.1
    heading: float = 0.5
    effort: float = 0.1
    alive: float = 0.05

    def __post_init__(self) -> None:
        if not self.margin_m > 0.0:
            raise ValueError(f"RewardWeights.margin_m must be > 0, got {self.margin_m!r}")
        if not 0.0 < self.value_at_margin < 1.0:
            raise ValueError(
                f"RewardWeights.value_at_margin must lie in (0, 1), got {self.value_at_margin!r}"
            )
        for name in ("heading", "effort", "alive"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"RewardWeights.{name} must lie in [0, 1], got {value!r}")


def tolerance(distance: Num, margin: float, value_at_margin: float) -> Num:
    """1 / (1 + k (d / margin)^2), k = 1 / value_at_margin - 1: 1 at 0, a long tail [-].

    >>> tolerance(0.0, 0.1, 0.1), round(tolerance(0.1, 0.1, 0.1), 12)
    (1.0, 0.1)
    """
    k = 1.0 / value_at_margin - 1.0
    x = distance / margin
    return 1.0 / (1.0 + k * x * x)


def step_reward(e1: Num, e2: Num, cos_e3: Num, effort: Num, weights: RewardWeights) -> Num:
    """The reward of one step (module docstring), for one robot or an array of robots.

    Args:
        e1: along-track error of the true pose [m].
        e2: cross-track error [m].
        cos_e3: cosine of the heading error [-].
        effort: squared norm of the normalised wheel commands, dimensionless, in [0, 2].
        weights: the reward's shape.

    Returns:
        The reward, in [0, 1].

    >>> step_reward(0.0, 0.0, 1.0, 0.0, RewardWeights())
    1.0
    """
    position = tolerance(np.sqrt(e1 * e1 + e2 * e2), weights.margin_m, weights.value_at_margin)
    heading = (1.0 - weights.heading) + weights.heading * 0.5 * (1.0 + cos_e3)
    spent = 1.0 - weights.effort * 0.5 * np.minimum(effort, 2.0)
    reward = weights.alive + (1.0 - weights.alive) * (position * heading * spent)
    if isinstance(e1, float):
        return float(reward)
    return reward
