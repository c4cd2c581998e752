"""Gymnasium environments (the optional ``gym`` extra: ``pip install 'skidsteer[gym]'``).

Importing this package registers ``skidsteer/Tracking-v0``
(:class:`~sandbox.gym.env.TrackingEnv`)::

    import gymnasium
    import sandbox.gym  # registers the environment

    env = gymnasium.make("skidsteer/Tracking-v0", level="paper-circle", render_mode="rgb_array")
    obs, info = env.reset(seed=0)

``gymnasium.make("sandbox.gym:skidsteer/Tracking-v0", ...)`` imports it on the fly, and
``gymnasium.make_vec("skidsteer/Tracking-v0", num_envs=N)`` builds the native vector
environment on batch physics (:class:`~sandbox.gym.vector.TrackingVectorEnv`; pass
``vectorization_mode="sync"`` for a ``SyncVectorEnv`` of single environments).

Modules: ``env`` (the environment), ``vector`` (the vector environment), ``spaces``
(observation and action modes), ``reward``, ``episodes`` (randomisation and levels),
``render`` (the top-down picture).
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("sandbox.gym needs gymnasium: pip install 'skidsteer[gym]'") from exc

ENV_ID = "skidsteer/Tracking-v0"
"""The environment's Gymnasium id."""


def register_envs() -> None:
    """Register the environments with Gymnasium (once; repeated calls do nothing)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="sandbox.gym.env:TrackingEnv",
            vector_entry_point="sandbox.gym.vector:TrackingVectorEnv",
        )


register_envs()

__all__ = ["ENV_ID", "register_envs"]
