"""Train PPO (Stable-Baselines3, default hyperparameters, plus VecNormalize) on paper-circle.

The learning check of the Gymnasium environment: PPO learns to track the paper's circle on
the native vector environment (batch physics), with the environment's default reward and
randomisation. Every ``--eval-every`` steps the deterministic policy runs full-length
episodes (60 s on ``paper-circle``) of the single environment, and the mean position error,
collisions and return are written to ``progress.csv``; at the end ``learning_curve.png``
plots them.

Needs the optional ``rl`` extra (``pip install 'skidsteer[rl]'``: stable-baselines3 and
torch). Run from the repository root::

    python examples/train_ppo.py --steps 200000 --envs 1 --out ppo-run

PPO collects ``n_steps = 2048`` steps per robot before each update, so with more robots it
makes fewer updates in the same number of steps: 200k steps are 97 updates with one robot
but 24 with four.

Stable-Baselines3 steps a ``VecEnv`` that resets a sub-environment in the step that ends
it; :class:`SB3VecEnv` adapts :class:`sandbox.gym.vector.TrackingVectorEnv` built with
``autoreset_mode="same_step"``.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import sandbox.gym  # noqa: F401  (registers the environment)
from sandbox.gym.env import TrackingEnv
from sandbox.gym.vector import TrackingVectorEnv

try:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize
except ImportError as exc:  # pragma: no cover - the rl extra is optional
    raise SystemExit("train_ppo.py needs the rl extra: pip install 'skidsteer[rl]'") from exc


class SB3VecEnv(VecEnv):  # type: ignore[misc]
    """A :class:`TrackingVectorEnv` as a Stable-Baselines3 ``VecEnv`` (same-step autoreset)."""

    def __init__(self, env: TrackingVectorEnv) -> None:
        self.env = env
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: np.ndarray = np.zeros((env.num_envs, 2), np.float32)

    def reset(self) -> np.ndarray:
        """Reset every robot (seeded by ``seed()`` once)."""
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        obs, _ = self.env.reset(seed=seed)
        self._reset_seeds()
        return np.asarray(obs)

    def step_async(self, actions: np.ndarray) -> None:
        """Keep the actions for ``step_wait``."""
        self._actions = np.asarray(actions, dtype=np.float32)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step every robot; ended ones come back reset, their last observation in info."""
        obs, reward, terminated, truncated, infos = self.env.step(self._actions)
        done = terminated | truncated
        out: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            info: dict[str, Any] = {
                "position_error_m": float(infos["position_error_m"][i]),
                "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
            }
            if done[i]:
                info["terminal_observation"] = infos["final_obs"][i]
            out.append(info)
        return np.asarray(obs), np.asarray(reward, dtype=np.float32), done, out

    def close(self) -> None:
        """Close the vector environment."""
        self.env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """An attribute of the vector environment, once per index."""
        return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of the vector environment."""
        setattr(self.env, attr_name, value)

    def env_method(
        self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any
    ) -> list[Any]:
        """Call a method of the vector environment."""
        return [getattr(self.env, method_name)(*args, **kwargs)]

    def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
        """No Gymnasium wrappers inside."""
        return [False] * len(self._get_indices(indices))


def evaluate(model: Any, norm: VecNormalize, level: str, seeds: Sequence[int]) -> dict[str, float]:
    """Deterministic full-length episodes of the single environment."""
    errors, returns, collisions, lengths = [], [], 0, []
    for seed in seeds:
        env = TrackingEnv(level)
        obs, _ = env.reset(seed=seed)
        total, err, steps = 0.0, 0.0, 0
        while True:
            action, _ = model.predict(norm.normalize_obs(obs[None, :]), deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action[0])
            total += float(reward)
            err += info["position_error_m"]
            steps += 1
            if terminated or truncated:
                collisions += int(info["collided"] or info["left_arena"])
                break
        errors.append(err / steps)
        returns.append(total)
        lengths.append(steps * env.sim.control_dt)
    return {
        "mean_position_error_m": float(np.mean(errors)),
        "return": float(np.mean(returns)),
        "collisions": collisions,
        "episode_s": float(np.mean(lengths)),
    }


class EvalCallback(BaseCallback):  # type: ignore[misc]
    """Evaluate every ``every`` steps and append a row to ``progress.csv``."""

    def __init__(
        self, every: int, level: str, seeds: Sequence[int], out: Path, start: float
    ) -> None:
        super().__init__()
        self.every, self.level, self.seeds, self.out, self.start = every, level, seeds, out, start
        self.next_eval = every
        self.rows: list[dict[str, float]] = []

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_eval:
            self.next_eval += self.every
            self.record()
        return True

    def record(self) -> None:
        """Evaluate now, append the row, save the model and the normalisation."""
        norm = self.model.get_vec_normalize_env()
        row = {
            "steps": self.num_timesteps,
            "wall_s": time.perf_counter() - self.start,
            **evaluate(self.model, norm, self.level, self.seeds),
        }
        self.rows.append(row)
        path = self.out / "progress.csv"
        new = not path.exists()
        with path.open("a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(row))
            if new:
                writer.writeheader()
            writer.writerow(row)
        print(
            f"{row['steps']:>8} steps  {row['wall_s']:7.0f} s  mean error "
            f"{100 * row['mean_position_error_m']:6.2f} cm  return {row['return']:8.1f}  "
            f"collisions {row['collisions']}",
            flush=True,
        )
        self.model.save(self.out / "model")
        norm.save(str(self.out / "vecnormalize.pkl"))


def plot(rows: list[dict[str, float]], out: Path, goal_m: float) -> None:
    """The learning curve: mean position error and return against training steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r["steps"] / 1000 for r in rows]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
    ax1.plot(steps, [100 * r["mean_position_error_m"] for r in rows], "o-")
    ax1.axhline(100 * goal_m, color="k", ls="--", lw=1, label=f"goal {100 * goal_m:.0f} cm")
    ax1.set_yscale("log")
    ax1.set_xlabel("training steps [thousands]")
    ax1.set_ylabel("mean position error [cm]")
    ax1.legend()
    ax2.plot(steps, [r["return"] for r in rows], "o-")
    ax2.set_xlabel("training steps [thousands]")
    ax2.set_ylabel("episode return (60 s)")
    fig.suptitle("PPO on paper-circle (default hyperparameters + VecNormalize)")
    fig.tight_layout()
    fig.savefig(out / "learning_curve.png", dpi=110)


def main(argv: Sequence[str] | None = None) -> int:
    """Train, evaluate along the way, write the curve and a summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000, help="training steps")
    parser.add_argument(
        "--envs",
        type=int,
        default=1,
        help="robots of the vector environment (PPO's rollout is 2048 x this)",
    )
    parser.add_argument("--level", default="paper-circle")
    parser.add_argument(
        "--train-duration",
        type=float,
        default=10.0,
        help="training episode length [s] (evaluation: the level's)",
    )
    parser.add_argument("--eval-every", type=int, default=20_000)
    parser.add_argument("--eval-seeds", type=int, default=2, help="evaluation episodes")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--out", type=Path, default=Path("ppo-run"))
    args = parser.parse_args(argv)

    torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "progress.csv").unlink(missing_ok=True)
    vec = TrackingVectorEnv(
        args.envs, args.level, duration_s=args.train_duration, autoreset_mode="same_step"
    )
    venv = VecNormalize(VecMonitor(SB3VecEnv(vec)))
    venv.seed(args.seed)
    model = PPO("MlpPolicy", venv, seed=args.seed, verbose=0)
    start = time.perf_counter()
    seeds = [10_000 + k for k in range(args.eval_seeds)]
    callback = EvalCallback(args.eval_every, args.level, seeds, args.out, start)
    model.learn(total_timesteps=args.steps, callback=callback)
    if not callback.rows or callback.rows[-1]["steps"] != model.num_timesteps:
        callback.record()
    wall = time.perf_counter() - start
    final = callback.rows[-1]
    summary = {
        "steps": model.num_timesteps,
        "wall_s": wall,
        "envs": args.envs,
        "train_duration_s": args.train_duration,
        **final,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(callback.rows, args.out, goal_m=0.05)
    verdict = (
        "met" if final["mean_position_error_m"] <= 0.05 and not final["collisions"] else "MISSED"
    )
    print(
        f"done: {model.num_timesteps} steps in {wall:.0f} s; mean position error "
        f"{100 * final['mean_position_error_m']:.2f} cm over {final['episode_s']:.0f} s "
        f"episodes, {final['collisions']} collisions (goal <= 5 cm, none: {verdict})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
