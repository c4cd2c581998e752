"""The environment as an RL user meets it: reward, bounds, seeds, levels, modes, copies."""

from __future__ import annotations

import copy
import functools
import math
import pickle

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from controllers import make_controller  # noqa: E402
from sandbox.gym.env import TrackingEnv  # noqa: E402
from sandbox.gym.reward import RewardWeights, step_reward, tolerance  # noqa: E402
from sandbox.gym.spaces import action_to_wheels, squash  # noqa: E402
from sandbox.sim.runner import controller_parameters  # noqa: E402
from sandbox.sim.simulation import command_to_wheels  # noqa: E402
from sandbox.world.level import load_level  # noqa: E402
from sandbox.world.shipped import shipped_levels  # noqa: E402
from sandbox.world.trajectories import make_trajectory  # noqa: E402

SHIPPED = [p.stem for p in shipped_levels()]
EPISODE_S = 8.0


# ----------------------------------------------------------------------------- reward


def test_tolerance_and_reward_values() -> None:
    # 1 on the path, value_at_margin at the margin, by the formula 1 / (1 + k x^2)
    assert tolerance(0.0, 0.1, 0.1) == 1.0
    assert tolerance(0.1, 0.1, 0.1) == pytest.approx(0.1)
    assert tolerance(0.2, 0.1, 0.1) == pytest.approx(1.0 / (1.0 + 9.0 * 4.0))
    w = RewardWeights()
    assert step_reward(0.0, 0.0, 1.0, 0.0, w) == 1.0
    # facing backwards on the path halves the tracking share (heading weight 0.5)
    assert step_reward(0.0, 0.0, -1.0, 0.0, w) == pytest.approx(w.alive + (1 - w.alive) * 0.5)
    # infinitely far off, full effort: only the survival share is left
    assert step_reward(1e9, 0.0, -1.0, 2.0, w) == pytest.approx(w.alive)
    with pytest.raises(ValueError, match="value_at_margin"):
        RewardWeights(value_at_margin=1.0)


def test_reward_is_bounded_whatever_the_agent_does() -> None:
    env = TrackingEnv("spline-rocks", duration_s=4.0)
    rng = np.random.default_rng(0)
    rewards = []
    for seed in range(3):
        env.reset(seed=seed)
        while True:
            _, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2))
            rewards.append(float(reward))
            if terminated or truncated:
                break
    assert min(rewards) >= 0.0 and max(rewards) <= 1.0


def crash_policy(env: TrackingEnv) -> np.ndarray:
    """Turn towards the nearest wall, then drive into it at full speed."""
    pose = env.sim.state.pose
    arena = env.level.arena
    gaps = [
        (pose.x, math.pi),
        (arena.width_m - pose.x, 0.0),
        (pose.y, -0.5 * math.pi),
        (arena.height_m - pose.y, 0.5 * math.pi),
    ]
    heading = min(gaps)[1]
    error = math.remainder(heading - pose.theta, 2.0 * math.pi)
    turn = max(-1.0, min(1.0, 2.0 * error))
    ahead = 1.0 if abs(error) < 0.3 else 0.0
    return np.clip([ahead - turn, ahead + turn], -1.0, 1.0)


def episode(env: TrackingEnv, policy: str) -> tuple[float, bool]:
    env.reset(seed=0)
    ctrl = None
    if policy == "smc1":
        ctrl = make_controller("smc1", controller_parameters(env.level, "smc1", None))
        ctrl.reset(env.level.robot, env.sim.rng.controller)
    total = 0.0
    while True:
        if policy == "wall":
            action = crash_policy(env)
        elif policy == "still":
            action = np.zeros(2)
        else:
            assert ctrl is not None
            wheels = command_to_wheels(ctrl.control(env.sim.observation), env.level)
            action = np.array([wheels.left, wheels.right]) / env.max_wheel
        _, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        if terminated or truncated:
            return total, terminated


@pytest.mark.parametrize("name", SHIPPED)
def test_crashing_never_pays(name: str) -> None:
    """Into the wall < standing still < smc1 through the environment, on every level."""
    env = TrackingEnv(name, duration_s=EPISODE_S, randomize=None)
    wall, crashed = episode(env, "wall")
    still, _ = episode(env, "still")
    tracked, tracked_crashed = episode(env, "smc1")
    assert crashed and not tracked_crashed
    assert wall < still < tracked


# ----------------------------------------------------------------------------- bounds


@pytest.mark.parametrize("name", SHIPPED)
def test_reference_rates_stay_inside_the_observation_bounds(name: str) -> None:
    """u_d and r_d are scaled by the robot's top speed and turn rate: |value| <= 1 holds."""
    level = load_level(next(p for p in shipped_levels() if p.stem == name))
    spec = level.robot
    top = spec.max_track_speed_mps
    top_rate = 2.0 * top / spec.track_gauge_m
    trajectory = make_trajectory(level.trajectory)
    dt = 1.0 / level.timing.control_hz
    samples = [trajectory.sample(k * dt) for k in range(round(level.timing.duration_s / dt) + 1)]
    assert max(abs(s.u_d) for s in samples) <= top
    assert max(abs(s.r_d) for s in samples) <= top_rate
    # the reference stays in the arena, so the pose observation's x_d, y_d are within [-1, 1]
    assert all(
        0 <= s.x <= level.arena.width_m and 0 <= s.y <= level.arena.height_m for s in samples
    )


@pytest.mark.parametrize("mode", ["errors", "pose"])
def test_observations_stay_in_their_space(mode: str) -> None:
    env = TrackingEnv("paper-circle-large-error", observation=mode, duration_s=3.0)
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=2)
    seen = [obs]
    for _ in range(150):
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2))
        seen.append(obs)
        if terminated or truncated:
            break
    values = np.array(seen)
    assert all(env.observation_space.contains(v) for v in values)
    assert np.abs(values).max() < 1.0 or mode == "pose"  # squashed errors never reach 1


def test_squashed_errors_invert() -> None:
    e = np.array([-0.5, -0.05, 0.0, 0.02, 3.0])
    x = squash(e)
    assert np.all(np.abs(x) < 1.0)
    assert np.allclose(0.1 * x / (1.0 - np.abs(x)), e)


# ----------------------------------------------------------------------------- modes


def test_twist_actions() -> None:
    wmax = np.array([10.0])
    straight = action_to_wheels("twist", np.array([[0.5, 0.0]]), wmax)
    spin = action_to_wheels("twist", np.array([[0.0, 1.0]]), wmax)
    assert straight.tolist() == [[5.0, 5.0]]  # half the top speed on both tracks
    assert spin.tolist() == [[-10.0, 10.0]]  # full turn rate in place, counter-clockwise
    env = TrackingEnv("paper-circle", action="twist", randomize=None, duration_s=2.0)
    env.reset(seed=0)
    for _ in range(50):
        _, _, _, _, info = env.step(np.array([0.0, 0.5], np.float32))
    assert info["pose"][2] > 1.0  # turned left by more than a radian in 1 s
    assert abs(info["pose"][0] - env.level.start.x_m) < 0.02  # nearly in place


def test_image_observation() -> None:
    env = TrackingEnv("paper-circle", observation="image", duration_s=1.0, image_size_px=(64, 48))
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["image"].shape == (48, 64, 3) and obs["image"].dtype == np.uint8
    first = obs["image"].copy()
    for _ in range(25):
        obs, *_ = env.step(np.array([1.0, 1.0], np.float32))
    moved = np.abs(obs["image"].astype(int) - first.astype(int)).sum(axis=2) > 60
    assert moved.any() and moved.mean() < 0.2  # the robot moved, the arena did not


# ----------------------------------------------------------------------------- seeds


def test_seeds_matter_by_default_on_the_physics_backend() -> None:
    env = TrackingEnv("paper-circle-stones")
    starts = {env.reset(seed=s)[1]["pose"] for s in (3, 4)}
    mus = set()
    for s in (3, 4):
        env.reset(seed=s)
        mus.add(env.level.robot.mu_lat)
    stones = {tuple(st.x_m for st in env.level.stones)}
    env.reset(seed=3)
    stones.add(tuple(st.x_m for st in env.level.stones))
    assert len(starts) == 2 and len(mus) == 2 and len(stones) == 2
    fixed = TrackingEnv("paper-circle-stones", randomize=None)
    assert len({fixed.reset(seed=s)[1]["pose"] for s in (3, 4)}) == 1


def test_reset_switches_levels() -> None:
    env = TrackingEnv("paper-circle", duration_s=1.0)
    _, info = env.reset(seed=0, options={"level": "paper-line"})
    assert info["level"] == "paper-line" and env.level.trajectory.kind == "line"
    _, info = env.reset(seed=1)  # the switch holds for later episodes
    assert info["level"] == "paper-line"
    with pytest.raises(ValueError, match="unknown"):
        env.reset(options={"lvl": "paper-line"})


# ----------------------------------------------------------------------------- copies


def test_pickle_and_deepcopy_continue_the_episode() -> None:
    env = TrackingEnv("spline-rocks", duration_s=3.0)
    env.reset(seed=7)
    rng = np.random.default_rng(3)
    for _ in range(40):
        env.step(rng.uniform(0, 1, 2))
    clones = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    actions = rng.uniform(0, 1, (30, 2))
    expected = [env.step(a)[0] for a in actions]
    for clone in clones:
        assert np.array_equal(np.array([clone.step(a)[0] for a in actions]), np.array(expected))
        # the generator for the next unseeded episode was copied too
    assert clones[0].reset()[1]["seed"] == env.reset()[1]["seed"]


def test_async_vector_env_with_spawn() -> None:
    make = functools.partial(TrackingEnv, "paper-circle", duration_s=1.0)
    venv = gymnasium.vector.AsyncVectorEnv([make, make], context="spawn")
    try:
        obs, _ = venv.reset(seed=5)
        for _ in range(5):
            obs, *_ = venv.step(np.full((2, 2), 0.4, np.float32))
    finally:
        venv.close()
    for i in range(2):
        env = make()
        single, _ = env.reset(seed=5 + i)
        for _ in range(5):
            single, *_ = env.step(np.full(2, 0.4, np.float32))
        assert np.array_equal(single, obs[i])
