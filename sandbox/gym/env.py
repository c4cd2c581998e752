"""``skidsteer/Tracking-v0``: trajectory tracking on a level as a Gymnasium environment.

One step is one control period of the level (``timing.control_hz``, 50 Hz by default):
the action's wheel speed commands are held over the level's physics substeps.

Observation, a ``Box`` of 8 ``float32`` values in physical units (``OBSERVATION_NAMES``):

====  ===========  =========================================================  =========
 i     name         meaning                                                    unit
====  ===========  =========================================================  =========
 0     e1           along-track error of the sensed pose, eq. (6)              m
 1     e2           cross-track error, eq. (6) (positive: left of reference)   m
 2     sin_e3       sine of the heading error theta - theta_d                  -
 3     cos_e3       cosine of the heading error                                -
 4     u_d          reference surge speed, eq. (10)                            m/s
 5     r_d          reference yaw rate, eq. (11)                               rad/s
 6     wheel_left   measured left wheel speed                                  rad/s
 7     wheel_right  measured right wheel speed                                 rad/s
====  ===========  =========================================================  =========

Values outside the space's bounds (errors beyond ``ERROR_BOUND_FACTOR`` arena diagonals,
reference rates beyond ``RATE_BOUND_FACTOR`` times the robot's limits) are clipped.

Action: the left and right wheel speed commands. With ``normalize_actions`` (default)
a ``Box(-1, 1, (2,))`` scaled by ``robot.max_wheel_speed_radps``; otherwise a
``Box(-W_max, W_max, (2,))`` in rad/s. Actions outside the box are clipped.

Reward per step, with the weights of :class:`RewardWeights`::

    reward = -(w_pos (e1^2 + e2^2) / s_pos^2 + w_head (1 - cos e3) + w_effort |a|^2)
             - collision_penalty  (only on the step that ends the episode by a collision)

with ``a`` the normalised action (wheel commands / W_max) and the errors of the *true*
pose. ``terminated``: the robot touched a wall or rock (the backend's contact count
grew) or its centre left the arena. ``truncated``: the level's duration is over.

Seeding: ``reset(seed=s)`` runs the level with seed ``s``, as ``skidsteer run --seed s``
does; ``reset()`` draws the next episode's seed from ``self.np_random``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from sandbox.sim.simulation import Simulation
from sandbox.world.level import Level, load_level
from sandbox.world.types import Observation, TrackingError, WheelSpeeds

OBSERVATION_NAMES = (
    "e1", "e2", "sin_e3", "cos_e3", "u_d", "r_d", "wheel_left", "wheel_right",
)
"""The observation's entries, in order (units in the module docstring)."""

ERROR_BOUND_FACTOR = 4.0
"""Bound of |e1|, |e2| in arena diagonals [-]."""

RATE_BOUND_FACTOR = 20.0
"""Bound of |u_d| and |r_d| in multiples of the robot's top speed and top turn rate [-]."""

TRAIL_LENGTH = 2000
"""Robot positions kept for the rendered trail."""

Obs = NDArray[np.float32]
Act = NDArray[np.float32]


@dataclass(frozen=True, slots=True)
class RewardWeights:
    """Weights of the reward (module docstring).

    Attributes:
        position: weight of the squared position error over ``position_scale_m^2`` [-].
        position_scale_m: position error that costs ``position`` per step [m].
        heading: weight of 1 - cos(e3) [-].
        effort: weight of the squared normalised wheel commands [-].
        collision: penalty on the step that ends the episode by a collision [-].
    """

    position: float = 1.0
    position_scale_m: float = 0.05
    heading: float = 0.5
    effort: float = 0.01
    collision: float = 100.0


def resolve_level_arg(level: str | Path | Level, overrides: Sequence[str] = ()) -> Level:
    """A level given as a ``Level``, a file or a shipped level's name, with overrides."""
    if isinstance(level, Level):
        if not overrides:
            return level
        from sandbox.world.level import apply_override, validate_level

        raw = level.model_dump(mode="json")
        for item in overrides:
            apply_override(raw, item)
        return validate_level(raw)
    from sandbox.world.shipped import resolve_level

    return load_level(resolve_level(str(level)), list(overrides))


class TrackingEnv(gymnasium.Env[Obs, Act]):
    """Track a level's reference with direct wheel speed commands.

    Args:
        level: a ``Level``, a level file, or a shipped level's name.
        backend: ``physics`` (default) or ``kinematic``.
        render_mode: None, ``"rgb_array"`` (frames as arrays) or ``"human"`` (a window).
        normalize_actions: actions in [-1, 1] (True) or in rad/s (False).
        overrides: ``KEY=VALUE`` level overrides, as ``--set``.
        randomize: per-episode randomisation, as ``skidsteer sweep --randomize``
            (``sandbox.tools.sweep.RANDOMIZE_OPTIONS``), drawn from the episode's seed.
        reward: the reward's weights.
        duration_s: overrides the level's duration (the truncation time) [s].
        size_px: rendered image's longer side [px].
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 25}  # noqa: RUF012

    def __init__(
        self,
        level: str | Path | Level = "paper-circle",
        *,
        backend: str = "physics",
        render_mode: str | None = None,
        normalize_actions: bool = True,
        overrides: Sequence[str] = (),
        randomize: Mapping[str, float] | None = None,
        reward: RewardWeights | None = None,
        duration_s: float | None = None,
        size_px: int = 480,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.base_level = resolve_level_arg(level, overrides)
        self.backend_name = backend
        self.randomize = dict(randomize or {})
        if self.randomize:
            from sandbox.tools.sweep import check_randomize

            check_randomize(self.randomize)
        self.weights = reward or RewardWeights()
        self.duration_s = duration_s
        self.normalize_actions = normalize_actions
        self.size_px = size_px

        spec = self.base_level.robot
        self.max_wheel = spec.max_wheel_speed_radps
        top_speed = spec.max_track_speed_mps
        top_rate = 2.0 * top_speed / spec.track_gauge_m
        arena = self.base_level.arena
        err = ERROR_BOUND_FACTOR * math.hypot(arena.width_m, arena.height_m)
        u_bound = RATE_BOUND_FACTOR * top_speed
        r_bound = RATE_BOUND_FACTOR * top_rate
        w = self.max_wheel
        high = np.array([err, err, 1.0, 1.0, u_bound, r_bound, w, w], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        a_high = np.float32(1.0 if normalize_actions else w)
        self.action_space = spaces.Box(-a_high, a_high, shape=(2,), dtype=np.float32)
        self._action_bound = float(a_high)
        self.metadata = {**self.metadata,
                         "render_fps": min(self.base_level.timing.control_hz, 50.0)}

        self.level = self.base_level
        self.sim = Simulation(self.level, backend=backend, duration_s=duration_s)
        self._trail: list[tuple[float, float]] = []
        self._renderer: Any = None
        self._window: Any = None
        self._clock: Any = None

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        """Start an episode (``options`` is unused); see the module docstring for seeds."""
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        level = self.base_level
        if self.randomize:
            from sandbox.tools.sweep import randomized_level

            level, _ = randomized_level(level, episode_seed, self.randomize)
        if level is not self.level or self._renderer is None:
            self._renderer = None  # the background depends on the level
        self.level = level
        self.sim = Simulation(level, backend=self.backend_name, seed=episode_seed,
                              duration_s=self.duration_s)
        obs = self.sim.observation
        self._trail = [(self.sim.state.pose.x, self.sim.state.pose.y)]
        if self.render_mode == "human":
            self._render_human()
        return self._vector(obs), self._info(obs, None)

    def step(self, action: Act) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold the wheel command for one control period."""
        if self.sim.done:
            raise RuntimeError("the episode is over; call reset()")
        a = np.asarray(action, dtype=np.float64).reshape(2)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {action!r}")
        a = np.clip(a, -self._action_bound, self._action_bound)
        scale = self.max_wheel if self.normalize_actions else 1.0
        wheels = WheelSpeeds(float(a[0]) * scale, float(a[1]) * scale)
        contacts_before = self.sim.backend.contacts
        obs = self.sim.step(wheels)
        state = self.sim.state
        pose = state.pose
        self._trail.append((pose.x, pose.y))
        if len(self._trail) > TRAIL_LENGTH:
            del self._trail[: len(self._trail) - TRAIL_LENGTH]

        arena = self.level.arena
        collided = self.sim.backend.contacts > contacts_before
        outside = not (0.0 <= pose.x <= arena.width_m and 0.0 <= pose.y <= arena.height_m)
        terminated = collided or outside
        truncated = self.sim.done and not terminated

        err = TrackingError.between(pose, obs.reference.pose)
        w = self.weights
        effort = float(np.sum((np.array([wheels.left, wheels.right]) / self.max_wheel) ** 2))
        cost = (
            w.position * (err.e1**2 + err.e2**2) / w.position_scale_m**2
            + w.heading * (1.0 - math.cos(err.e3))
            + w.effort * effort
        )
        reward = -cost - (w.collision if collided else 0.0)
        info = self._info(obs, err)
        info.update(collided=collided, left_arena=outside,
                    wheel_command_radps=(wheels.left, wheels.right))
        if self.render_mode == "human":
            self._render_human()
        return self._vector(obs), reward, terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:
        """The current frame (``rgb_array``), or draw it in the window (``human``)."""
        if self.render_mode == "rgb_array":
            return self._frame()
        if self.render_mode == "human":
            self._render_human()
        return None

    def close(self) -> None:
        """Close the window, if one was opened (safe to call twice)."""
        if self._window is not None:
            import pygame

            pygame.display.quit()
            self._window = None
            self._clock = None

    # ------------------------------------------------------------------ helpers

    def _vector(self, obs: Observation) -> Obs:
        err = TrackingError.between(obs.pose, obs.reference.pose)
        ref = obs.reference
        values = np.array(
            [err.e1, err.e2, math.sin(err.e3), math.cos(err.e3), ref.u_d, ref.r_d,
             obs.wheel_speeds.left, obs.wheel_speeds.right],
            dtype=np.float32,
        )
        space = self.observation_space
        assert isinstance(space, spaces.Box)
        return np.clip(values, space.low, space.high)

    def _info(self, obs: Observation, err: TrackingError | None) -> dict[str, Any]:
        state = self.sim.state
        if err is None:
            err = TrackingError.between(state.pose, obs.reference.pose)
        return {
            "t": obs.t,
            "seed": self.sim.seed,
            "pose": (state.pose.x, state.pose.y, state.pose.theta),
            "position_error_m": math.hypot(err.e1, err.e2),
            "heading_error_rad": math.remainder(err.e3, 2.0 * math.pi),
            "contacts": self.sim.backend.contacts,
        }

    def _frame(self) -> NDArray[np.uint8]:
        from sandbox.gym.render import TopDownRenderer

        if self._renderer is None:
            self._renderer = TopDownRenderer(self.level, self.size_px, self.sim.duration_s)
        ref = self.sim.observation.reference
        frame: NDArray[np.uint8] = self._renderer.frame(
            self.sim.state.pose, (ref.x, ref.y), self._trail, self.sim.backend.rock_poses()
        )
        return frame

    def _render_human(self) -> None:
        import pygame  # only the human render mode needs a window

        frame = self._frame()
        if self._window is None:
            pygame.display.init()
            pygame.display.set_caption(f"skidsteer: {self.level.name}")
            self._window = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
            self._clock = pygame.time.Clock()
        surface = pygame.surfarray.make_surface(np.ascontiguousarray(frame.transpose(1, 0, 2)))
        self._window.blit(surface, (0, 0))
        pygame.event.pump()
        pygame.display.flip()
        self._clock.tick(self.metadata["render_fps"])
