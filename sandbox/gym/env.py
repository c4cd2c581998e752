"""``skidsteer/Tracking-v0``: trajectory tracking on a level as a Gymnasium environment.

One step is one control period of the level (``timing.control_hz``, 50 Hz by default):
the action's wheel speed commands are held over the level's physics substeps.

- Observations and actions: ``sandbox.gym.spaces`` (modes ``errors``, ``pose``, ``image``;
  ``wheels``, ``twist``; every vector entry in [-1, 1]).
- Reward: ``sandbox.gym.reward``, in [0, 1] per step, 0 on a terminating step.
- ``terminated``: the robot touched a wall or rock (the backend's contact count grew) or
  its centre left the arena (``arena.walls = false``). ``truncated``: the episode's
  duration (the level's, or ``duration_s``) is over.
- Seeds: ``sandbox.gym.episodes``. ``reset(seed=s)`` randomises the start pose, the
  friction and the stones from ``s`` (``randomize=None`` fixes them) and seeds the run
  as ``skidsteer run --seed s`` does; ``reset()`` draws the next episode's seed from
  ``self.np_random``. ``reset(options={"level": ...})`` switches to another level (a
  name, a file or a ``Level``) for this and later episodes; the spaces stay the same.
- Copies: the environment pickles and deep-copies (its state is the constructor's
  arguments, the episode's level and seed and the actions since the reset; a copy
  replays them, which repeats the episode bit for bit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from numpy.typing import NDArray

from sandbox.gym.episodes import (
    DEFAULT_RANDOMIZE,
    LevelArg,
    episode_level,
    randomize_options,
    resolve_level_arg,
)
from sandbox.gym.reward import REWARD_RANGE, RewardWeights, step_reward
from sandbox.gym.spaces import (
    ACTION_MODES,
    DEFAULT_IMAGE_SIZE_PX,
    OBSERVATION_NAMES,
    Scales,
    action_space,
    action_to_wheels,
    camera_for_observation,
    check_mode,
    cos_sin,
    features,
    observation_space,
    tracking_errors,
)
from sandbox.sim.simulation import Simulation
from sandbox.world.level import Level
from sandbox.world.types import Observation, TrackingError, WheelSpeeds

TRAIL_LENGTH = 2000
"""Robot positions kept for the rendered trail."""

Act = NDArray[np.float32]

__all__ = ["OBSERVATION_NAMES", "RewardWeights", "TrackingEnv"]


class TrackingEnv(gymnasium.Env[Any, Any]):
    """Track a level's reference with wheel speed or twist commands.

    Args:
        level: a ``Level``, a level file, or a shipped level's name.
        backend: ``physics`` (default) or ``kinematic``.
        render_mode: None, ``"rgb_array"`` (frames as arrays) or ``"human"`` (a window).
        observation: ``errors`` (default), ``pose`` or ``image`` (``sandbox.gym.spaces``).
        action: ``wheels`` (default) or ``twist``.
        normalize_actions: ``wheels`` actions in [-1, 1] (True) or in rad/s (False).
        overrides: ``KEY=VALUE`` level overrides, as ``--set``.
        randomize: what a seed randomises, ``{option: amount}`` of
            ``sandbox.tools.sweep.RANDOMIZE_OPTIONS``; the default is every option at its
            default amount; None fixes the episode (``sandbox.gym.episodes``).
        reward: the reward's shape (``sandbox.gym.reward.RewardWeights``).
        duration_s: the episode length (the truncation time) instead of the level's [s].
        size_px: the rendered image's longer side [px].
        image_size_px: width and height of the ``image`` observation [px].
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 25}  # noqa: RUF012

    def __init__(
        self,
        level: LevelArg = "paper-circle",
        *,
        backend: str = "physics",
        render_mode: str | None = None,
        observation: str = "errors",
        action: str = "wheels",
        normalize_actions: bool = True,
        overrides: Sequence[str] = (),
        randomize: Mapping[str, float] | None = DEFAULT_RANDOMIZE,
        reward: RewardWeights | None = None,
        duration_s: float | None = None,
        size_px: int = 480,
        image_size_px: tuple[int, int] = DEFAULT_IMAGE_SIZE_PX,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        check_mode("action", action, ACTION_MODES)
        if not normalize_actions and action != "wheels":
            raise ValueError("normalize_actions=False needs action='wheels'")
        self._args: dict[str, Any] = {
            "level": level,
            "backend": backend,
            "render_mode": render_mode,
            "observation": observation,
            "action": action,
            "normalize_actions": normalize_actions,
            "overrides": tuple(overrides),
            "randomize": None if randomize is None else dict(randomize),
            "reward": reward,
            "duration_s": duration_s,
            "size_px": size_px,
            "image_size_px": tuple(image_size_px),
        }
        self.render_mode = render_mode
        self.base_level = resolve_level_arg(level, overrides)
        self.backend_name = backend
        self.randomize = randomize_options(randomize)
        self.weights = reward or RewardWeights()
        self.duration_s = duration_s
        self.observation_mode = observation
        self.action_mode = action
        self.normalize_actions = normalize_actions
        self.size_px = size_px
        self.image_size_px = (int(image_size_px[0]), int(image_size_px[1]))
        self.observation_space = observation_space(observation, self.image_size_px)
        self.action_space = action_space()
        if not normalize_actions:
            w = np.float32(self.base_level.robot.max_wheel_speed_radps)
            self.action_space = gymnasium.spaces.Box(-w, w, shape=(2,), dtype=np.float32)
        self.reward_range = REWARD_RANGE
        self._set_level(self.base_level)
        self.sim = Simulation(self.level, backend=backend, duration_s=duration_s)
        self._episode_seed = self.sim.seed
        self._actions: list[NDArray[np.float64]] = []
        self._over = False
        self._trail: list[tuple[float, float]] = []
        self._renderer: Any = None
        self._camera_renderer: Any = None
        self._window: Any = None
        self._clock: Any = None

    def _set_level(self, level: Level) -> None:
        self.level = level
        self._scales = Scales.of([level])
        self.max_wheel = level.robot.max_wheel_speed_radps
        self.metadata = {**self.metadata, "render_fps": min(level.timing.control_hz, 50.0)}

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode; ``options={"level": ...}`` switches levels (module docstring)."""
        super().reset(seed=seed)
        if options and "level" in options:
            self.base_level = resolve_level_arg(options["level"])
        unknown = set(options or {}) - {"level"}
        if unknown:
            raise ValueError(f"reset options: unknown {sorted(unknown)}; known: ['level']")
        episode_seed = seed if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        return self._start(episode_seed)

    def _start(self, episode_seed: int) -> tuple[Any, dict[str, Any]]:
        level = episode_level(self.base_level, episode_seed, self.randomize)
        self._renderer = None  # the background depends on the level
        self._set_level(level)
        self._episode_seed = episode_seed
        self.sim = Simulation(
            level, backend=self.backend_name, seed=episode_seed, duration_s=self.duration_s
        )
        self._actions = []
        self._over = False
        self._camera_renderer = None
        obs = self.sim.observation
        self._trail = [(self.sim.state.pose.x, self.sim.state.pose.y)]
        if self.render_mode == "human":
            self._render_human()
        return self._observe(obs), self._info(obs, None)

    def step(self, action: Act) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold the action's wheel commands for one control period."""
        if self.sim.done or self._over:
            raise RuntimeError("the episode is over; call reset()")
        a = np.asarray(action, dtype=np.float64).reshape(2)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {action!r}")
        self._actions.append(a.copy())
        if self.normalize_actions:
            cmd = action_to_wheels(self.action_mode, a[None, :], np.array([self.max_wheel]))[0]
        else:
            cmd = np.clip(a, -self.max_wheel, self.max_wheel)
        wheels = WheelSpeeds(float(cmd[0]), float(cmd[1]))
        contacts_before = self.sim.backend.contacts
        obs = self.sim.step(wheels)
        pose = self.sim.state.pose
        self._trail.append((pose.x, pose.y))
        if len(self._trail) > TRAIL_LENGTH:
            del self._trail[: len(self._trail) - TRAIL_LENGTH]

        arena = self.level.arena
        collided = self.sim.backend.contacts > contacts_before
        outside = not (0.0 <= pose.x <= arena.width_m and 0.0 <= pose.y <= arena.height_m)
        terminated = collided or outside
        truncated = self.sim.done and not terminated
        self._over = terminated

        ref = obs.reference
        e1, e2, e3 = tracking_errors(
            np.array([[pose.x, pose.y, pose.theta]]), np.array([[ref.x, ref.y, ref.theta]])
        )
        effort = np.square(cmd / self.max_wheel).sum(keepdims=True)
        reward = (
            0.0
            if terminated
            else float(step_reward(e1, e2, cos_sin(e3)[0], effort, self.weights)[0])
        )
        err = TrackingError.between(pose, ref.pose)
        info = self._info(obs, err)
        info.update(
            collided=collided, left_arena=outside, wheel_command_radps=(wheels.left, wheels.right)
        )
        if self.render_mode == "human":
            self._render_human()
        return self._observe(obs), reward, terminated, truncated, info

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

    # ------------------------------------------------------------------ copies

    def __getstate__(self) -> dict[str, Any]:
        """The constructor's arguments, the random state and the episode so far."""
        return {
            "args": self._args,
            "base_level": self.base_level,
            "np_random": self._np_random,
            "np_random_seed": self._np_random_seed,
            "episode_seed": self._episode_seed,
            "actions": list(self._actions),
            "started": bool(self._trail),
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuild the environment and replay the episode's actions (bit for bit)."""
        args = dict(state["args"])
        level = args.pop("level")
        self.__init__(level, **args)  # type: ignore[misc]
        self.base_level = state["base_level"]
        if state["started"]:
            self._start(state["episode_seed"])
            for action in state["actions"]:
                self.step(action)
        self._np_random = state["np_random"]
        self._np_random_seed = state["np_random_seed"]

    # ------------------------------------------------------------------ helpers

    def _observe(self, obs: Observation) -> Any:
        ref = obs.reference
        vector = features(
            self.observation_mode,
            np.array([[obs.pose.x, obs.pose.y, obs.pose.theta]]),
            np.array([[ref.x, ref.y, ref.theta, ref.u_d, ref.r_d]]),
            np.array([[obs.wheel_speeds.left, obs.wheel_speeds.right]]),
            self._scales,
        )[0]
        if self.observation_mode != "image":
            return vector
        return {"image": self._camera_frame(), "state": vector}

    def _camera_frame(self) -> NDArray[np.uint8]:
        if self._camera_renderer is None:
            from sandbox.sensing.vision.camera import Camera
            from sandbox.sensing.vision.render import FrameRenderer

            spec = camera_for_observation(self.level, self.image_size_px)
            rng = np.random.default_rng([self._episode_seed, 0x1A6E])
            self._camera_renderer = FrameRenderer(self.level, Camera(spec, self.level.arena), rng)
        frame = self._camera_renderer.render(self.sim.state.pose, self.sim.backend.rock_poses())
        return np.array(frame, dtype=np.uint8)

    def _info(self, obs: Observation, err: TrackingError | None) -> dict[str, Any]:
        state = self.sim.state
        if err is None:
            err = TrackingError.between(state.pose, obs.reference.pose)
        return {
            "t": obs.t,
            "seed": self.sim.seed,
            "level": self.level.name,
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
