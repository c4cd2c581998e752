"""The Gymnasium environment: API conformance, determinism, termination, rendering."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from sandbox.gym import ENV_ID  # noqa: E402
from sandbox.gym.env import TrackingEnv  # noqa: E402
from sandbox.gym.spaces import OBSERVATION_NAMES  # noqa: E402
from sandbox.sim.runner import run_level  # noqa: E402
from sandbox.world.level import load_level  # noqa: E402
from tests.conftest import LEVELS, ROOT  # noqa: E402


@pytest.mark.parametrize("backend", ["physics", "kinematic"])
def test_check_env(backend: str) -> None:
    env = gymnasium.make(ENV_ID, level="paper-circle-stones", backend=backend, duration_s=2.0)
    check_env(env.unwrapped)
    env.close()


def test_spaces() -> None:
    env = TrackingEnv("paper-circle")
    assert env.observation_space.shape == (len(OBSERVATION_NAMES["errors"]),)
    assert env.observation_space.dtype == np.float32
    assert np.all(env.observation_space.low == -1.0) and np.all(env.observation_space.high == 1.0)
    assert np.all(env.action_space.high == 1.0) and np.all(env.action_space.low == -1.0)
    raw = TrackingEnv("paper-circle", normalize_actions=False)
    assert np.all(raw.action_space.high == np.float32(raw.level.robot.max_wheel_speed_radps))
    pose = TrackingEnv("paper-circle", observation="pose")
    assert pose.observation_space.shape == (12,)
    with pytest.raises(ValueError, match="observation must be one of"):
        TrackingEnv("paper-circle", observation="lidar")
    with pytest.raises(ValueError, match="action must be one of"):
        TrackingEnv("paper-circle", action="torque")


def rollout(env: TrackingEnv, seed: int, steps: int) -> tuple[np.ndarray, list[float]]:
    obs, _ = env.reset(seed=seed)
    action_rng = np.random.default_rng(seed)
    observations, rewards = [obs], []
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(
            action_rng.uniform(0.2, 0.6, 2).astype(np.float32)
        )
        observations.append(obs)
        rewards.append(float(reward))
        if terminated or truncated:
            break
    return np.array(observations), rewards


@pytest.mark.parametrize("backend", ["physics", "kinematic"])
def test_same_seed_same_rollout(backend: str) -> None:
    a = rollout(
        TrackingEnv(
            "paper-circle-stones", backend=backend, randomize={"start_xy_m": 0.05, "mu_scale": 0.1}
        ),
        3,
        300,
    )
    b = rollout(
        TrackingEnv(
            "paper-circle-stones", backend=backend, randomize={"start_xy_m": 0.05, "mu_scale": 0.1}
        ),
        3,
        300,
    )
    assert a[0].tobytes() == b[0].tobytes()
    assert a[1] == b[1]
    c = rollout(
        TrackingEnv(
            "paper-circle-stones", backend=backend, randomize={"start_xy_m": 0.05, "mu_scale": 0.1}
        ),
        4,
        300,
    )
    assert not np.array_equal(a[0][0], c[0][0])


def test_unseeded_resets_follow_the_first_seed() -> None:
    env = TrackingEnv("paper-circle", backend="kinematic")
    env.reset(seed=11)
    seeds = [env.reset()[1]["seed"] for _ in range(3)]
    env.reset(seed=11)
    assert [env.reset()[1]["seed"] for _ in range(3)] == seeds


def test_steps_match_the_runner() -> None:
    """The environment is the runner's simulation: the same wheel commands, the same path."""
    level = load_level(LEVELS / "paper-circle.toml")
    result = run_level(
        level, controller="kanayama", backend="physics", seed=0, duration_s=3.0, plots=False
    )
    cols = result.sim.log.columns()
    env = TrackingEnv(level, normalize_actions=False, duration_s=3.0, randomize=None)
    env.reset(seed=0)
    poses = []
    for wl, wr in zip(cols["wl_cmd"], cols["wr_cmd"], strict=True):
        _, _, _, truncated, info = env.step(np.array([wl, wr]))
        poses.append(info["pose"])
    assert truncated
    # float64 actions in rad/s: the environment repeats the run bit for bit
    assert np.array_equal(np.array(poses)[:-1, :2], np.column_stack([cols["x"], cols["y"]])[1:])


def test_truncated_at_the_level_duration() -> None:
    env = TrackingEnv("paper-line", backend="kinematic", duration_s=1.0)
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
        assert not terminated
        steps += 1
    assert steps == 50
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, np.float32))


def test_terminated_on_collision() -> None:
    env = TrackingEnv("paper-line", backend="physics", overrides=["start.x_m=2.3"], duration_s=10.0)
    env.reset(seed=0)
    for _ in range(500):
        _, reward, terminated, _, info = env.step(np.ones(2, np.float32))
        if terminated:
            break
    assert terminated and info["collided"] and info["contacts"] > 0
    assert float(reward) == 0.0  # a terminating step earns nothing


def test_terminated_on_leaving_the_arena() -> None:
    env = TrackingEnv(
        "paper-line", backend="kinematic", overrides=["start.x_m=2.3"], duration_s=10.0
    )
    env.reset(seed=0)
    for _ in range(500):
        _, _, terminated, _, info = env.step(np.ones(2, np.float32))
        if terminated:
            break
    assert terminated and info["left_arena"] and not info["collided"]


def test_rgb_array_render() -> None:
    env = gymnasium.make(ENV_ID, level="spline-rocks", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.array([0.5, 0.6], np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert max(frame.shape[:2]) == 480
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5  # floor, walls, path, robot, rocks
    env.close()


def test_human_render_opens_a_window_lazily() -> None:
    pytest.importorskip("pygame")
    env = TrackingEnv("paper-circle", render_mode="human", duration_s=0.2)
    assert env.render_mode == "human"
    env.reset(seed=0)
    env.step(np.zeros(2, np.float32))
    assert env.render() is None
    env.close()
    env.close()


def test_bad_render_mode() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        TrackingEnv("paper-circle", render_mode="ascii")


def test_environment_module_does_not_import_pygame() -> None:
    code = (
        "import sys; sys.modules['pygame'] = None\n"
        "import gymnasium, numpy as np, sandbox.gym\n"
        "env = gymnasium.make('skidsteer/Tracking-v0', render_mode='rgb_array')\n"
        "env.reset(seed=0); env.step(np.zeros(2, np.float32)); env.render()\n"
        "print('ok')\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"


def test_make_imports_the_module_on_the_fly() -> None:
    code = (
        "import gymnasium\n"
        "env = gymnasium.make('sandbox.gym:skidsteer/Tracking-v0', level='paper-line')\n"
        "print(env.reset(seed=0)[0].shape)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "(8,)"
