"""Batch physics: many robots in one space follow single-robot physics runs exactly."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sandbox.backends.physics import PhysicsBackend
from sandbox.sim.runner import run_level
from sandbox.tools.batch import BatchPhysics, run_batch
from sandbox.tools.sweep import randomized_level
from sandbox.world.errors import LevelError
from sandbox.world.level import Level, load_level
from sandbox.world.types import Pose, WheelSpeeds
from tests.conftest import LEVELS

OPTIONS = {"start_xy_m": 0.05, "start_theta_deg": 10.0, "mu_scale": 0.1, "stone_jitter_m": 0.02}
TOLERANCE_M = 1e-9


def seeded_levels(name: str, count: int) -> list[Level]:
    base = load_level(LEVELS / f"{name}.toml")
    return [randomized_level(base, seed, OPTIONS)[0] for seed in range(count)]


def open_loop_commands(count: int, steps: int) -> np.ndarray:
    """Wheel commands [rad/s] that curve around the arena's middle without reaching a wall."""
    rng = np.random.default_rng(1)
    base = rng.uniform(3.0, 4.0, (1, count, 1)) + np.array([0.0, 1.0])
    return base + rng.uniform(-0.5, 0.5, (steps, count, 2))


@pytest.mark.parametrize("name", ["paper-circle", "paper-circle-stones", "spline-rocks"])
def test_batch_matches_single_robot_runs(name: str) -> None:
    count, steps = 8, 600  # 12 s at 50 Hz
    levels = seeded_levels(name, count)
    commands = open_loop_commands(count, steps)
    batch = BatchPhysics(levels, vectorize=True)
    for k in range(steps):
        batch.advance(commands[k, :, 0], commands[k, :, 1], 10)
    poses = batch.poses()
    worst = 0.0
    for i, level in enumerate(levels):
        single = PhysicsBackend(level, np.random.default_rng(0))
        for k in range(steps):
            single.advance(WheelSpeeds(*commands[k, i]), 10)
        state = single.state()
        worst = max(worst, math.hypot(state.pose.x - poses[i, 0], state.pose.y - poses[i, 1]))
        assert abs(state.pose.theta - poses[i, 2]) < TOLERANCE_M
        assert state == batch.state(i)
        assert single.contacts == batch.contacts[i]
        assert single.rock_poses() == batch.rock_poses(i)
    assert worst < TOLERANCE_M


def test_bumps_are_driven_over_in_the_batch() -> None:
    levels = seeded_levels("paper-circle-stones", 4)
    results = run_batch(levels, "kanayama", seeds=[0, 1, 2, 3], duration_s=20.0, vectorize=True)
    summaries = [r.summary for r in results]
    batch = BatchPhysics(levels, vectorize=True)
    assert any(w.bumps for w in batch._worlds)  # bumps: the point-by-point branch runs
    for i, level in enumerate(levels):
        single = run_level(level, controller="kanayama", seed=i, duration_s=20.0, plots=False)
        assert np.array_equal(results[i].sim.log.array(), single.sim.log.array())
        for key in (
            "rms_position_error_m",
            "max_position_error_m",
            "final_position_error_m",
            "control_effort_rad2ps2",
            "chattering_radps2",
            "contact_steps",
            "passed",
            "physics_steps",
            "control_steps",
            "seed",
            "backend",
        ):
            assert summaries[i][key] == single.summary[key], key


def test_run_batch_with_a_movable_rock_and_plugin_controller() -> None:
    levels = seeded_levels("spline-rocks", 3)
    results = run_batch(
        levels,
        "examples/my_controller.py:MyController",
        seeds=[4, 5, 6],
        duration_s=15.0,
        vectorize=True,
    )
    summaries = [r.summary for r in results]
    for i, level in enumerate(levels):
        single = run_level(
            level,
            controller="examples/my_controller.py:MyController",
            seed=4 + i,
            duration_s=15.0,
            plots=False,
        )
        assert summaries[i]["rms_position_error_m"] == single.summary["rms_position_error_m"]
        assert summaries[i]["contact_steps"] == single.summary["contact_steps"]


def test_robots_pass_through_each_other() -> None:
    level = load_level(LEVELS / "paper-line.toml")
    batch = BatchPhysics([level, level, level], vectorize=True)
    batch.advance([4.0, 4.0, -4.0], [4.0, 4.0, -4.0], round(level.timing.physics_hz))  # 1 s
    poses = batch.poses()
    assert np.array_equal(poses[0], poses[1])  # overlapping all along, no push
    assert poses[0, 0] > level.start.x_m + 0.05 > level.start.x_m - 0.05 > poses[2, 0]
    assert batch.contacts.tolist() == [0, 0, 0]


def test_a_movable_rock_belongs_to_its_own_robot() -> None:
    # two robots drive into the same movable rock: each pushes only its own copy
    raw_rock = ["stones=[{kind='rock', x_m=1.5, y_m=0.5, radius_m=0.03, mass_kg=0.05}]"]
    base = load_level(
        LEVELS / "paper-line.toml", ["start.x_m=1.2", "start.y_m=0.5", "start.theta_deg=0"]
    )
    from sandbox.tools.sweep import apply_overrides

    with_rock = apply_overrides(base, raw_rock)
    batch = BatchPhysics([with_rock, with_rock], vectorize=True)
    batch.advance([6.0, 0.0], [6.0, 0.0], round(3 * base.timing.physics_hz))  # 3 s
    pushed, still = batch.rock_poses(0)[0], batch.rock_poses(1)[0]
    assert pushed.x > 1.52 and still == Pose(1.5, 0.5, 0.0)
    assert batch.contacts[0] > 0 and batch.contacts[1] == 0


def test_reset_repeats_bit_for_bit() -> None:
    levels = seeded_levels("paper-circle-stones", 3)
    batch = BatchPhysics(levels, vectorize=True)
    batch.advance([4.0] * 3, [5.0] * 3, 2000)
    first = batch.poses()
    batch.reset()
    assert batch.physics_steps == 0
    batch.advance([4.0] * 3, [5.0] * 3, 2000)
    assert batch.poses().tobytes() == first.tobytes()


FLAKY = """
from sandbox.world.types import TwistCommand


class Flaky:
    def reset(self, spec, rng):
        self.fails = rng.uniform() < 0.5

    def control(self, obs):
        if self.fails and obs.t >= 1.0:
            raise RuntimeError("gave up")
        return TwistCommand(obs.reference.u_d, 0.0, obs.reference.r_d)
"""


def test_a_failing_controller_stops_only_its_robot(tmp_path: Path) -> None:
    path = tmp_path / "flaky.py"
    path.write_text(FLAKY)
    spec = f"{path}:Flaky"
    levels = seeded_levels("paper-circle", 6)
    summaries = [
        r.summary
        for r in run_batch(levels, spec, seeds=list(range(6)), duration_s=3.0, vectorize=True)
    ]
    assert len(summaries) == 6
    failed = [s for s in summaries if s["error"]]
    assert 0 < len(failed) < 6
    for i, summary in enumerate(summaries):
        single = run_level(levels[i], controller=spec, seed=i, duration_s=3.0, plots=False)
        assert summary["error"] == single.summary["error"]
        assert summary["control_steps"] == single.summary["control_steps"]
        assert summary["physics_steps"] == single.summary["physics_steps"]
        assert summary["contact_steps"] == single.summary["contact_steps"]
        assert summary["rms_position_error_m"] == single.summary["rms_position_error_m"]
    assert all("raised at t = 1.000 s: RuntimeError('gave up')" in s["error"] for s in failed)


def test_incompatible_levels_and_views() -> None:
    a = load_level(LEVELS / "paper-circle.toml")
    b = load_level(LEVELS / "paper-circle.toml", ["timing.physics_hz=1000"])
    with pytest.raises(LevelError, match=r"same timing\.physics_hz"):
        BatchPhysics([a, b])
    wider = load_level(LEVELS / "paper-circle.toml", ["arena.width_m=3.0"])
    assert BatchPhysics([a, wider]).n == 2  # each robot has its own world, arena and all
    view = BatchPhysics([a]).view(0)
    with pytest.raises(RuntimeError, match="whole batch"):
        view.advance(WheelSpeeds(1.0, 1.0), 1)
    with pytest.raises(ValueError, match="finite"):
        BatchPhysics([a]).advance([math.nan], [1.0], 1)
