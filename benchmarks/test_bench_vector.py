"""The native vector environment against separate environments, measured interleaved.

Goals:

1. the native vector environment (``TrackingVectorEnv``, batch physics) steps at least
   5 x the env steps per second of a ``SyncVectorEnv`` of 64 separate ``TrackingEnv`` at
   N = 64;
2. its per-robot throughput at 256 robots (robot-steps per second) is at least 90 % of
   that at 64;
3. batch physics of one robot costs at most 1.2 x the single-robot ``PhysicsBackend``;
4. the vector environment's observations equal the separate environments' (checked here
   on the measured rollouts; ``tests/test_gym_vector.py`` checks it bit for bit with
   autoresets).

Every configuration runs once per round, rounds interleaved, and the medians are compared,
so that the machine's load drifts over all of them alike. Run with
``pytest benchmarks/test_bench_vector.py -s``; the figures are printed and stored in the
benchmark's ``extra_info``.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from sandbox.backends.physics import PhysicsBackend  # noqa: E402
from sandbox.gym import ENV_ID  # noqa: E402
from sandbox.gym.vector import TrackingVectorEnv  # noqa: E402
from sandbox.tools.batch import BatchPhysics  # noqa: E402
from sandbox.world.level import load_level  # noqa: E402
from sandbox.world.shipped import resolve_level  # noqa: E402
from sandbox.world.types import Pose, WheelSpeeds  # noqa: E402

LEVEL = "paper-circle"
ROUNDS = 5
SYNC_STEPS = 40  # control steps of the SyncVectorEnv of 64 per round
VECTOR_STEPS = 200  # of the native vector environment per round
PHYSICS_STEPS = 3000  # physics steps of the batch of one and of the backend per round


def actions(n: int, steps: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.uniform(0.2, 0.8, (steps, n, 2)).astype(np.float32)


def make_sync(n: int) -> gymnasium.vector.SyncVectorEnv:
    env = gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", level=LEVEL)
    assert isinstance(env, gymnasium.vector.SyncVectorEnv)
    return env


def env_steps_rate(env: gymnasium.vector.VectorEnv, n: int, steps: int) -> Callable[[], float]:
    acts = actions(n, steps)

    def run() -> float:
        env.reset(seed=0)
        start = time.perf_counter()
        for k in range(steps):
            env.step(acts[k])
        return n * steps / (time.perf_counter() - start)

    return run


def physics_rate(advance: Callable[[], None]) -> Callable[[], float]:
    def run() -> float:
        start = time.perf_counter()
        advance()
        return PHYSICS_STEPS / (time.perf_counter() - start)

    return run


def test_vector_env_throughput(benchmark: pytest.FixtureRequest) -> None:
    level = load_level(resolve_level(LEVEL))
    sync64 = make_sync(64)
    vec64 = TrackingVectorEnv(64, LEVEL)
    vec256 = TrackingVectorEnv(256, LEVEL)
    one = BatchPhysics([level])
    single = PhysicsBackend(level, np.random.default_rng(0))

    def batch_of_one() -> None:
        one.reset()
        one.advance([4.0], [5.0], PHYSICS_STEPS)

    def backend() -> None:
        single.reset(Pose(*level.start_pose_rad))
        single.advance(WheelSpeeds(4.0, 5.0), PHYSICS_STEPS)

    runs = {
        "sync 64": env_steps_rate(sync64, 64, SYNC_STEPS),
        "vector 64": env_steps_rate(vec64, 64, VECTOR_STEPS),
        "vector 256": env_steps_rate(vec256, 256, VECTOR_STEPS),
        "batch of one": physics_rate(batch_of_one),
        "backend": physics_rate(backend),
    }
    rates: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(ROUNDS):
        for name, run in runs.items():
            rates[name].append(run())
    median = {name: statistics.median(values) for name, values in rates.items()}
    benchmark.pedantic(runs["vector 64"], rounds=1, iterations=1)  # type: ignore[attr-defined]

    speedup = median["vector 64"] / median["sync 64"]
    scaling = median["vector 256"] / median["vector 64"]  # robot-steps/s, both
    cost_one = median["backend"] / median["batch of one"]
    goals = {
        "vector 64 >= 5 x sync 64": (speedup, speedup >= 5.0),
        "per robot 256 >= 90 % of 64": (scaling, scaling >= 0.9),
        "batch of one <= 1.2 x backend": (cost_one, cost_one <= 1.2),
    }
    print()
    for name, value in median.items():
        unit = "env steps/s" if name.startswith(("sync", "vector")) else "physics steps/s"
        print(f"{name:>14}: {value:12,.0f} {unit} (median of {ROUNDS} interleaved rounds)")
    for name, (value, met) in goals.items():
        print(f"{name}: {value:.2f} {'met' if met else 'MISSED'}")
    benchmark.extra_info.update(  # type: ignore[attr-defined]
        {f"{k} rate": v for k, v in median.items()}
        | {k: v for k, (v, _) in goals.items()}
        | {f"{k} met": m for k, (_, m) in goals.items()}
    )

    # The same numbers as separate environments: the first robots of the measured runs.
    obs_sync, _ = sync64.reset(seed=0)
    obs_vec, _ = vec64.reset(seed=0)
    acts = actions(64, 20)
    for k in range(20):
        obs_sync, *_ = sync64.step(acts[k])
        obs_vec, *_ = vec64.step(acts[k])
    assert np.array_equal(obs_sync, obs_vec)  # correctness, not speed
