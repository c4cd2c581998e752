"""The native vector environment: N robots of ``skidsteer/Tracking-v0`` on batch physics.

``gymnasium.make_vec("skidsteer/Tracking-v0", num_envs=N)`` (or with
``vectorization_mode="vector_entry_point"``) builds a :class:`TrackingVectorEnv`: one
:class:`~sandbox.tools.batch.physics.BatchPhysics` steps the N robots in one process, each
in its own world, and the observations and rewards of all of them are computed at once.
Sub-environment i behaves as a :class:`~sandbox.gym.env.TrackingEnv` would with the same
arguments, seeded with ``seed + i`` (as Gymnasium's ``SyncVectorEnv`` seeds its
environments): the same episodes, observations and rewards, bit for bit (a test checks).

Autoreset follows Gymnasium's default, ``AutoresetMode.NEXT_STEP``: the step after a
sub-environment's episode ended resets it (its action is ignored) and returns its first
observation with reward 0, ``terminated`` and ``truncated`` False. With
``autoreset_mode="same_step"`` (``AutoresetMode.SAME_STEP``, what Stable-Baselines3
expects) the step that ends an episode resets the sub-environment at once and returns the
next episode's first observation, the last one in ``infos["final_obs"]`` (rows where
``infos["_final_obs"]`` is True). The next episode's seed comes from that
sub-environment's own generator, as ``TrackingEnv.reset()`` draws it.

Observation modes ``errors`` and ``pose`` and both action modes are supported; ``image``
needs the single environment (``vectorization_mode="sync"``). Every level of one vector
environment (and every level switched to with ``reset(options={"level": ...})``) must
share the physics and control rates and the robot's contacts per track.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from sandbox.gym.episodes import (
    DEFAULT_RANDOMIZE,
    LevelArg,
    episode_level,
    randomize_options,
    resolve_level_arg,
)
from sandbox.gym.reward import RewardWeights, step_reward
from sandbox.gym.spaces import (
    ACTION_MODES,
    Scales,
    action_space,
    action_to_wheels,
    check_mode,
    cos_sin,
    features,
    observation_space,
    tracking_errors,
)
from sandbox.sim.simulation import RandomStreams, make_sensor
from sandbox.tools.batch.physics import BatchPhysics
from sandbox.world.level import Level
from sandbox.world.trajectories import make_trajectory
from sandbox.world.types import Pose

FloatArray = NDArray[np.float64]


class _ReferenceTables:
    """The reference of a level at every control step, (steps + 1, 5), built once per path."""

    def __init__(self) -> None:
        self._tables: dict[tuple[str, float, int], FloatArray] = {}

    def get(self, level: Level, total_steps: int) -> FloatArray:
        key = (level.trajectory.model_dump_json(), level.timing.control_hz, total_steps)
        table = self._tables.get(key)
        if table is None:
            trajectory = make_trajectory(level.trajectory)
            dt = 1.0 / level.timing.control_hz
            rows = []
            for k in range(total_steps + 1):
                ref = trajectory.sample(k * dt)
                rows.append((ref.x, ref.y, ref.theta, ref.u_d, ref.r_d))
            table = np.array(rows, dtype=np.float64)
            self._tables[key] = table
        return table


class TrackingVectorEnv(VectorEnv[Any, Any, Any]):
    """N tracking environments stepped together on batch physics (module docstring).

    Args:
        num_envs: the number of robots N.
        level: the level of every robot (a ``Level``, a file or a shipped level's name).
        observation: ``errors`` (default) or ``pose``.
        action: ``wheels`` (default) or ``twist``.
        overrides: ``KEY=VALUE`` level overrides, as ``--set``.
        randomize: what a seed randomises (``sandbox.gym.episodes``); None fixes episodes.
        reward: the reward's shape.
        duration_s: the episode length instead of the level's [s].
        render_mode: must be None (render a single ``TrackingEnv`` to watch a robot).
        backend: must be ``physics``.
        vectorize: passed to ``BatchPhysics`` (None: numpy from 8 robots on).
        autoreset_mode: ``"next_step"`` (default) or ``"same_step"`` (module docstring).
        **ignored: other ``TrackingEnv`` arguments that do not apply here (``size_px``).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 (Gymnasium's class attribute)
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(
        self,
        num_envs: int = 1,
        level: LevelArg = "paper-circle",
        *,
        observation: str = "errors",
        action: str = "wheels",
        overrides: Sequence[str] = (),
        randomize: Mapping[str, float] | None = DEFAULT_RANDOMIZE,
        reward: RewardWeights | None = None,
        duration_s: float | None = None,
        render_mode: str | None = None,
        backend: str = "physics",
        vectorize: bool | None = None,
        autoreset_mode: str = "next_step",
        **ignored: Any,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if observation == "image":
            raise ValueError(
                "the vector environment has no image observations; use "
                "vectorization_mode='sync' with observation='image'"
            )
        if backend != "physics":
            raise ValueError(f"the vector environment runs the physics backend, got {backend!r}")
        if render_mode is not None:
            raise ValueError("the vector environment does not render; render a TrackingEnv")
        unknown = set(ignored) - {"size_px", "image_size_px", "normalize_actions"}
        if unknown:
            raise TypeError(f"TrackingVectorEnv got unexpected arguments {sorted(unknown)}")
        if not ignored.get("normalize_actions", True):
            raise ValueError("the vector environment takes normalised actions only")
        check_mode("action", action, ACTION_MODES)
        check_mode("autoreset_mode", autoreset_mode, ("next_step", "same_step"))
        self.metadata = {**self.metadata, "autoreset_mode": AutoresetMode[autoreset_mode.upper()]}
        self._same_step = autoreset_mode == "same_step"
        self.num_envs = num_envs
        self.render_mode = None
        self.base_level = resolve_level_arg(level, overrides)
        self.randomize = randomize_options(randomize)
        self.weights = reward or RewardWeights()
        self.duration_s = duration_s
        self.observation_mode = observation
        self.action_mode = action
        self.single_observation_space = observation_space(observation, (0, 0))
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._vectorize = vectorize
        self._tables = _ReferenceTables()
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._batch: BatchPhysics | None = None
        n = num_envs
        self._levels: list[Level] = [self.base_level] * n
        self._seeds = np.zeros(n, dtype=np.int64)
        self._k = np.zeros(n, dtype=np.int64)
        self._total = np.ones(n, dtype=np.int64)
        self._refs: list[FloatArray] = [np.zeros((1, 5))] * n
        self._sensors: list[Any] = [None] * n
        self._sensed = np.zeros((n, 3))
        self._needs_reset = np.zeros(n, dtype=bool)
        self._check_timing(self.base_level)

    def _check_timing(self, level: Level) -> None:
        first = self.base_level if self._batch is None else self._levels[0]
        if level.timing.control_hz != first.timing.control_hz:
            raise ValueError(
                "every level of a vector environment needs the same "
                f"timing.control_hz ({first.timing.control_hz}), got "
                f"{level.timing.control_hz}"
            )

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        """Reset every sub-environment; ``seed`` is an int (sub-env i gets seed + i) or a list.

        ``options={"level": ...}`` switches every sub-environment's level.
        """
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"expected {n} seeds, got {len(seeds)}")
        if options:
            unknown = set(options) - {"level"}
            if unknown:
                raise ValueError(f"reset options: unknown {sorted(unknown)}; known: ['level']")
            if "level" in options:
                level = resolve_level_arg(options["level"])
                self._check_timing(level)
                self.base_level = level
        episode_seeds = [self._episode_seed(i, s) for i, s in enumerate(seeds)]
        levels = [episode_level(self.base_level, s, self.randomize) for s in episode_seeds]
        self._batch = BatchPhysics(levels, vectorize=self._vectorize)
        for i, s in enumerate(episode_seeds):
            self._begin(i, levels[i], s)
        self._needs_reset[:] = False
        self._scales = Scales.of(self._levels)
        self._measure(list(range(n)), self._batch.poses())
        return self._features(), self._infos(np.zeros(n, bool), np.zeros(n, bool))

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Step every robot one control period; sub-environments that ended are reset."""
        batch = self._batch
        if batch is None:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        a = np.asarray(actions, dtype=np.float64).reshape(n, 2)
        if not np.all(np.isfinite(a)):
            raise ValueError("actions must be finite")
        resetting = self._needs_reset.copy()
        wheels = action_to_wheels(self.action_mode, a, self._scales.max_wheel)
        wheels[resetting] = 0.0
        before = batch.contacts
        batch.advance(wheels[:, 0], wheels[:, 1], self._levels[0].timing.substeps)
        self._k += 1
        poses = batch.poses()
        contacts = batch.contacts
        collided = contacts > before
        x, y = poses[:, 0], poses[:, 1]
        outside = ~(
            (x >= 0.0) & (x <= self._scales.width) & (y >= 0.0) & (y <= self._scales.height)
        )
        terminated = (collided | outside) & ~resetting
        truncated = (self._k >= self._total) & ~terminated & ~resetting
        refs = self._reference_now()
        e1, e2, e3 = tracking_errors(poses, refs)
        effort = np.square(wheels / self._scales.max_wheel[:, None]).sum(axis=1)
        reward = step_reward(e1, e2, cos_sin(e3)[0], effort, self.weights)
        reward = np.where(terminated | resetting, 0.0, reward)
        infos = self._infos(collided & ~resetting, outside & ~resetting)
        self._measure(np.flatnonzero(~resetting).tolist(), poses)
        if self._same_step:
            ended = terminated | truncated
            infos["final_obs"] = self._features()
            infos["_final_obs"] = ended
            resetting = ended
        for i in np.flatnonzero(resetting).tolist():
            s = self._episode_seed(i, None)
            level = episode_level(self.base_level, s, self.randomize)
            batch.reset_robot(i, level)
            self._begin(i, level, s)
        if resetting.any():
            self._scales = Scales.of(self._levels)
            self._measure(np.flatnonzero(resetting).tolist(), batch.poses())
        obs = self._features()
        self._needs_reset = (terminated | truncated) & (not self._same_step)
        return obs, reward, terminated, truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to close: the batch lives in this process."""

    # ------------------------------------------------------------------ helpers

    def _episode_seed(self, i: int, seed: int | None) -> int:
        if seed is not None:
            self._rngs[i], _ = seeding.np_random(seed)
            return seed
        rng = self._rngs[i]
        if rng is None:
            rng, _ = seeding.np_random()
            self._rngs[i] = rng
        return int(rng.integers(0, 2**31 - 1))

    def _begin(self, i: int, level: Level, seed: int) -> None:
        self._levels[i] = level
        self._seeds[i] = seed
        self._k[i] = 0
        duration = level.timing.duration_s if self.duration_s is None else self.duration_s
        total = max(1, round(duration * level.timing.control_hz))
        self._total[i] = total
        self._refs[i] = self._tables.get(level, total)
        if level.sensor.kind == "truth":
            self._sensors[i] = None
        else:
            sensor = make_sensor(level, RandomStreams.from_seed(seed).sensor)
            sensor.reset(Pose(*level.start_pose_rad))
            self._sensors[i] = sensor

    def _reference_now(self) -> FloatArray:
        k = np.minimum(self._k, self._total)
        first = self._refs[0]
        if all(ref is first for ref in self._refs):  # one path for all: one gather
            return first[k]
        return np.array([ref[j] for ref, j in zip(self._refs, k.tolist(), strict=True)])

    def _measure(self, rows: list[int], true: FloatArray) -> None:
        """The sensed poses of ``rows`` (one sensor reading each) into ``_sensed``."""
        assert self._batch is not None
        batch = self._batch
        self._sensed[rows] = true[rows]
        for i in rows:
            sensor = self._sensors[i]
            if sensor is not None:
                reading = sensor.measure(batch.state(i), batch.rock_poses(i))
                self._sensed[i] = tuple(reading.pose)

    def _features(self) -> Any:
        assert self._batch is not None
        return features(
            self.observation_mode,
            self._sensed,
            self._reference_now(),
            self._batch.wheel_speeds(),
            self._scales,
        )

    def _infos(self, collided: NDArray[np.bool_], outside: NDArray[np.bool_]) -> dict[str, Any]:
        assert self._batch is not None
        poses = self._batch.poses()
        refs = self._reference_now()
        e1, e2, e3 = tracking_errors(poses, refs)
        values: dict[str, Any] = {
            "t": self._k * (1.0 / self._levels[0].timing.control_hz),
            "seed": self._seeds.copy(),
            "position_error_m": np.hypot(e1, e2),
            "heading_error_rad": np.remainder(e3 + np.pi, 2.0 * np.pi) - np.pi,
            "contacts": self._batch.contacts,
            "collided": collided,
            "left_arena": outside,
        }
        mask = np.ones(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {}
        for key, value in values.items():
            infos[key] = value
            infos[f"_{key}"] = mask
        return infos
