"""The native vector environment: Gymnasium's API and autoreset, and single-env results."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from sandbox.gym import ENV_ID  # noqa: E402
from sandbox.gym.env import TrackingEnv  # noqa: E402
from sandbox.gym.vector import TrackingVectorEnv  # noqa: E402

# Starts near the right wall so that some robots crash: terminations, truncations and
# autoresets all happen within a few seconds.
CRASHY = {"level": "paper-line", "overrides": ("start.x_m=2.15",), "duration_s": 1.5}
STEPS = 160


def actions(n: int) -> np.ndarray:
    rng = np.random.default_rng(4)
    return rng.uniform(-0.2, 1.0, (STEPS, n, 2)).astype(np.float32)


def single_rollouts(n: int, seed: int, acts: np.ndarray, same_step: bool) -> list[dict]:
    """What N separate environments give, with Gymnasium's autoreset done by hand."""
    out = []
    for i in range(n):
        env = TrackingEnv(**CRASHY)
        obs, _ = env.reset(seed=seed + i)
        rows = {"obs": [obs], "reward": [], "terminated": [], "truncated": [], "final": {}}
        pending = False
        for k in range(STEPS):
            if pending:  # next-step autoreset: this step only resets
                obs, _ = env.reset()
                reward, terminated, truncated = 0.0, False, False
                pending = False
            else:
                obs, reward, terminated, truncated, _ = env.step(acts[k, i])
                if terminated or truncated:
                    if same_step:
                        rows["final"][k] = obs
                        obs, _ = env.reset()
                    else:
                        pending = True
            rows["obs"].append(obs)
            rows["reward"].append(float(reward))
            rows["terminated"].append(terminated)
            rows["truncated"].append(truncated)
        out.append(rows)
    return out


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_vector_env_repeats_single_envs_bit_for_bit(mode: str) -> None:
    n, seed = 8, 11  # 8 robots: the numpy path of batch physics
    acts = actions(n)
    venv = TrackingVectorEnv(n, autoreset_mode=mode, **CRASHY)
    obs, _ = venv.reset(seed=seed)
    got = {"obs": [obs], "reward": [], "terminated": [], "truncated": [], "final": []}
    for k in range(STEPS):
        obs, reward, terminated, truncated, infos = venv.step(acts[k])
        got["obs"].append(obs)
        got["reward"].append(reward)
        got["terminated"].append(terminated)
        got["truncated"].append(truncated)
        if mode == "same_step":
            got["final"].append((infos["_final_obs"].copy(), infos["final_obs"].copy()))
    expected = single_rollouts(n, seed, acts, mode == "same_step")
    obs_v = np.array(got["obs"])
    crashes = 0
    for i, rows in enumerate(expected):
        assert np.array_equal(np.array(rows["obs"]), obs_v[:, i]), i
        assert np.array(rows["reward"]).tobytes() == np.array(got["reward"])[:, i].tobytes()
        assert rows["terminated"] == np.array(got["terminated"])[:, i].tolist()
        assert rows["truncated"] == np.array(got["truncated"])[:, i].tolist()
        crashes += sum(rows["terminated"])
        if mode == "same_step":
            for k, final in rows["final"].items():
                mask, finals = got["final"][k]
                assert mask[i] and np.array_equal(finals[i], final)
    assert crashes > 0  # the episodes did end by collisions, not only by time


def test_make_vec_builds_the_native_vector_env() -> None:
    venv = gymnasium.make_vec(
        ENV_ID,
        num_envs=3,
        vectorization_mode="vector_entry_point",
        level="paper-circle",
        duration_s=1.0,
    )
    assert isinstance(venv.unwrapped, TrackingVectorEnv)
    assert venv.observation_space.shape == (3, 8)
    assert venv.action_space.shape == (3, 2)
    obs, infos = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    obs, reward, _, _, infos = venv.step(np.zeros((3, 2), np.float32))
    assert reward.shape == (3,) and np.all((reward >= 0) & (reward <= 1))
    assert infos["position_error_m"].shape == (3,) and infos["_position_error_m"].all()
    sync = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", duration_s=1.0)
    assert isinstance(sync, gymnasium.vector.SyncVectorEnv)


def test_vector_env_switches_levels_and_rejects_what_it_cannot_do() -> None:
    venv = TrackingVectorEnv(2, "paper-circle", duration_s=1.0)
    venv.reset(seed=0, options={"level": "spline-rocks"})
    assert [lv.name for lv in venv._levels] == ["spline-rocks"] * 2
    with pytest.raises(ValueError, match="image"):
        TrackingVectorEnv(2, observation="image")
    with pytest.raises(RuntimeError, match="reset"):
        TrackingVectorEnv(2).step(np.zeros((2, 2)))
