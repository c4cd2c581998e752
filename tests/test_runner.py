"""The run loop: determinism, summaries, and runs that fail midway."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sandbox.sim.log import read_csv
from sandbox.sim.runner import EXIT_ABORTED, run_level
from sandbox.sim.simulation import Simulation
from sandbox.world.level import load_level, validate_level
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, TwistCommand, WheelSpeeds
from tests.conftest import BASE_LEVEL, LEVELS, merge

BACKENDS = ["kinematic", "physics"]


@pytest.mark.parametrize("backend", BACKENDS)
def test_same_seed_same_log_bit_for_bit(backend: str) -> None:
    level = load_level(LEVELS / "paper-circle-stones.toml")
    a = run_level(level, backend=backend, seed=7, duration_s=8.0, plots=False)
    b = run_level(level, backend=backend, seed=7, duration_s=8.0, plots=False)
    assert np.array_equal(a.sim.log.array(), b.sim.log.array())
    assert a.sim.log.array().tobytes() == b.sim.log.array().tobytes()


def test_different_seeds_differ_on_kinematic_backend() -> None:
    level = load_level(LEVELS / "paper-circle.toml")
    a = run_level(level, backend="kinematic", seed=1, duration_s=5.0, plots=False)
    b = run_level(level, backend="kinematic", seed=2, duration_s=5.0, plots=False)
    assert a.summary["kinematic_x_icr_v_m"] != b.summary["kinematic_x_icr_v_m"]
    assert not np.array_equal(a.sim.log.array(), b.sim.log.array())


def test_log_round_trips_through_csv(tmp_path: Path) -> None:
    level = validate_level(BASE_LEVEL)
    result = run_level(level, backend="kinematic", out_dir=tmp_path, plots=False)
    columns, drivers = read_csv(tmp_path / "log.csv")
    original = result.sim.log.columns()
    for name, values in original.items():
        assert np.array_equal(columns[name], values), name
    assert set(drivers) == {"controller"}


def test_feedforward_follows_exactly_on_ideal_kinematics() -> None:
    """With x_ICRv = 0, no lag and a start on the path, feedforward has no error at all."""
    raw = merge(
        BASE_LEVEL,
        {
            "robot": {"wheel_time_constant_s": 0.0},
            "kinematic": {"x_icr_v_m": 0.0},
            "start": {"x_m": 1.0, "y_m": 0.5, "theta_deg": 0.0},
        },
    )
    raw["trajectory"] = {
        "kind": "circle",
        "center_m": [1.0, 1.0],
        "radius_m": 0.5,
        "phase_deg": -90.0,
        "speed_mps": 0.1,
    }
    level = validate_level(raw)
    result = run_level(level, backend="kinematic", plots=False)
    assert result.summary["max_position_error_m"] < 1e-9


class _Faulty:
    """Returns a NaN command from t = 1 s on."""

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        pass

    def control(self, obs: Observation) -> TwistCommand:
        return TwistCommand(math.nan if obs.t >= 1.0 else 0.05, 0.0, 0.0)


class _Raises:
    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        pass

    def control(self, obs: Observation) -> WheelSpeeds:
        if obs.t >= 0.5:
            raise ZeroDivisionError("boom")
        return WheelSpeeds(1.0, 1.0)


@pytest.mark.parametrize(
    ("controller", "message"), [(_Faulty(), "non-finite"), (_Raises(), "boom")]
)
def test_run_failing_midway_keeps_log_and_summary(
    controller: object, message: str, tmp_path: Path
) -> None:
    level = validate_level(BASE_LEVEL)
    result = run_level(
        level,
        controller=controller,
        backend="kinematic",  # type: ignore[arg-type]
        out_dir=tmp_path,
    )
    assert result.exit_code == EXIT_ABORTED
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert message in summary["error"]
    assert "t = " in summary["error"]
    assert summary["passed"] is False
    rows = (tmp_path / "log.csv").read_text().splitlines()
    assert 1 < len(rows) < 1 + 5 * 50
    assert summary["control_steps"] == len(rows) - 1


class _ResetRaises:
    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        raise RuntimeError("no calibration")

    def control(self, obs: Observation) -> WheelSpeeds:  # pragma: no cover - never called
        return WheelSpeeds(0.0, 0.0)


def test_controller_failing_in_reset_still_writes_summary(tmp_path: Path) -> None:
    level = validate_level(BASE_LEVEL)
    result = run_level(
        level,
        controller=_ResetRaises(),
        backend="kinematic",  # type: ignore[arg-type]
        out_dir=tmp_path,
        plots=False,
    )
    assert result.exit_code == EXIT_ABORTED
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert "raised in reset" in summary["error"] and "no calibration" in summary["error"]


class _Float32:
    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        pass

    def control(self, obs: Observation) -> WheelSpeeds:
        return WheelSpeeds(np.float32(3.0), np.float32(3.5))  # type: ignore[arg-type]


def test_numpy_scalars_are_accepted_as_commands() -> None:
    level = validate_level(BASE_LEVEL)
    result = run_level(
        level,
        controller=_Float32(),
        backend="kinematic",  # type: ignore[arg-type]
        plots=False,
    )
    assert result.summary["error"] is None
    assert result.sim.log.columns()["wr_cmd"][0] == 3.5


def test_wrong_command_type_is_reported() -> None:
    sim = Simulation(validate_level(BASE_LEVEL), backend="kinematic")
    with pytest.raises(ValueError, match="expected a TwistCommand or WheelSpeeds"):
        sim.step((1.0, 1.0))  # type: ignore[arg-type]
