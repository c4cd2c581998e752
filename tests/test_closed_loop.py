"""Closed-loop behaviour of the controllers on the simulator.

- The sliding variables of ``smc1``, numerically differentiated along a kinematic run,
  follow the reaching law -k s - q sat(s / phi); ``smc1-paper`` leaves the residual that
  docs/paper.md (first strategy) derives; ``smc2``'s heading surface follows its law while
  the printed mapping (eq. 18) breaks the surge surface by exactly U - u.
- Convergence from the paper's large initial errors, on both backends.
- Chattering after settling stays within what the reference itself asks of the wheels.
- Contract: every registered controller on every shipped level.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from controllers import CONTROLLERS, make_controller
from sandbox.sim.runner import RunResult, run_level
from sandbox.world.level import Level, load_level
from tests.conftest import LEVELS, shipped_level_paths

IDEAL = ["robot.wheel_time_constant_s=0", "kinematic.x_icr_v_m=0"]
"""The paper's unicycle exactly: no wheel lag, no sway."""


def sat(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.clip(x, -1.0, 1.0)


def moderate_error_level(speed: float = 0.1) -> Level:
    """The paper's circle from 10 cm outside and 0.3 rad off, on the ideal unicycle."""
    return load_level(
        LEVELS / "paper-circle.toml",
        [*IDEAL, "start.y_m=0.45", "start.theta_deg=17", f"trajectory.speed_mps={speed}"],
    )


def reference_columns(result: RunResult) -> dict[str, NDArray[np.float64]]:
    samples = [result.sim.trajectory.sample(t) for t in result.sim.log.columns()["t"]]
    return {name: np.array([getattr(s, name) for s in samples]) for name in ("u_d", "r_d", "du_d")}


def unsaturated(result: RunResult) -> NDArray[np.bool_]:
    c = result.sim.log.columns()
    wmax = result.sim.level.robot.max_wheel_speed_radps
    return np.maximum(np.abs(c["wl_cmd"]), np.abs(c["wr_cmd"])) < 0.999 * wmax


def residual(s: NDArray[np.float64], w: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
    """Forward difference of s over each control period minus the law at its start."""
    return np.diff(s) / dt - w[:-1]


def test_smc1_follows_its_reaching_law_along_a_run() -> None:
    result = run_level(moderate_error_level(), controller="smc1", backend="kinematic", plots=False)
    c, ref = result.sim.log.columns(), reference_columns(result)
    p = make_controller("smc1").params  # type: ignore[attr-defined]
    dt = result.sim.control_dt
    s1 = c["e1"]
    s2 = c["e3"] + np.arctan(p.k0 * ref["u_d"] * c["e2"])
    w1 = -p.k1 * s1 - p.q1 * sat(s1 / p.phi1)
    w2 = -p.k2 * s2 - p.q2 * sat(s2 / p.phi2)
    ok = unsaturated(result)[:-1]
    assert ok.mean() > 0.95
    moving = (np.abs(w2[:-1]) > 1e-3) & ok  # the reaching phase
    assert moving.sum() > 50
    for s, w in ((s1, w1), (s2, w2)):
        r = residual(s, w, dt)[moving]
        # Zero-order hold over 20 ms leaves an O(dt) residual: a few per cent.
        assert np.sqrt(np.mean(r**2)) < 0.05 * np.sqrt(np.mean(w[:-1][moving] ** 2))
    assert abs(s2[-1]) < p.phi2 and abs(s1[-1]) < p.phi1


def test_smc1_paper_leaves_the_residual_the_errata_predicts() -> None:
    """Printed eq. (12): ds2 - w2 = k0 u_d^2 sin e3 (1/D - 1/(1 - a^2)) - k0 u_d e1 r / D."""
    level = load_level(LEVELS / "paper-circle-large-error.toml", IDEAL)
    result = run_level(level, controller="smc1-paper", backend="kinematic", plots=False)
    c, ref = result.sim.log.columns(), reference_columns(result)
    p = make_controller("smc1-paper").params  # type: ignore[attr-defined]
    dt = result.sim.control_dt
    e1, e2, e3 = c["e1"], c["e2"], c["theta"] - c["theta_ref"]  # the paper's unwrapped e3
    a = p.k0 * ref["u_d"] * e2
    s2 = e3 + np.arctan(a)
    w2 = -p.k2 * s2 - p.q2 * sat(s2 / p.phi2)
    radius, d = level.robot.wheel_radius_m, level.robot.track_gauge_m
    r = radius * (c["wr_cmd"] - c["wl_cmd"]) / d  # the yaw rate the robot got
    big_d = 1 + a**2
    predicted = (
        p.k0 * ref["u_d"] ** 2 * np.sin(e3) * (1 / big_d - 1 / (1 - a**2))
        - p.k0 * ref["u_d"] * e1 * r / big_d
    )
    ok = unsaturated(result)[:-1] & (ref["u_d"][:-1] > 0)
    measured = residual(s2, w2, dt)[ok]
    rms = np.sqrt(np.mean(measured**2))
    assert rms > 0.05 * np.sqrt(np.mean(w2[:-1][ok] ** 2))  # it is there (about 11 %)
    # and it is the errata's, up to the O(dt) of the zero-order hold
    assert np.sqrt(np.mean((measured - predicted[:-1][ok]) ** 2)) < 0.05 * rms


def test_smc2_heading_follows_its_law_and_eq18_breaks_the_surge_surface() -> None:
    result = run_level(moderate_error_level(), controller="smc2", backend="kinematic", plots=False)
    c = result.sim.log.columns()
    p = make_controller("smc2").params  # type: ignore[attr-defined]
    dt = result.sim.control_dt
    ok = unsaturated(result)[:-1]
    s3 = c["e3"]
    w3 = -p.k3 * s3 - p.q3 * sat(s3 / p.phi3)
    r3 = residual(s3, w3, dt)[ok]
    assert np.sqrt(np.mean(r3**2)) < 0.05 * np.sqrt(np.mean(w3[:-1][ok] ** 2))
    # s1 = e1: the robot's surge is U = sqrt(u^2 + v^2) (eq. 18), not the law's u, so
    # ds1 - w1 = U - u >= 0. Reconstruct U from the wheel commands (eq. 19).
    spec = result.sim.level.robot
    radius = spec.wheel_radius_m
    surge = radius * (c["wl_cmd"] + c["wr_cmd"]) / 2  # U of eq. (18)-(19)
    yaw = radius * (c["wr_cmd"] - c["wl_cmd"]) / spec.track_gauge_m
    ref = reference_columns(result)
    s1 = c["e1"]
    w1 = -p.k1 * s1 - p.q1 * sat(s1 / p.phi1)
    u_law = -yaw * c["e2"] + ref["u_d"] * np.cos(c["e3"]) + w1  # eq. (16), v_d = 0
    r1 = residual(s1, w1, dt)
    assert np.all(surge >= -1e-12)  # the printed mapping never reverses
    mapping_gap = (surge - u_law)[:-1]
    assert np.sqrt(np.mean(mapping_gap[ok] ** 2)) > 1e-3  # eq. (18) does change the surge
    assert np.sqrt(np.mean((r1 - mapping_gap)[ok] ** 2)) < 0.05 * np.sqrt(
        np.mean(mapping_gap[ok] ** 2)
    )


CONVERGING = [
    "smc1",
    "kanayama",
    "icr-smc",
    "pure-pursuit",
    "stanley",
    "lqr",
    "mpc",
    "icr-adaptive",
]


@pytest.mark.parametrize("backend", ["kinematic", "physics"])
@pytest.mark.parametrize("level_name", ["paper-line-large-error", "paper-circle-large-error"])
@pytest.mark.parametrize("controller", CONVERGING)
def test_converges_from_the_papers_large_errors(
    controller: str, level_name: str, backend: str
) -> None:
    level = load_level(LEVELS / f"{level_name}.toml")
    result = run_level(level, controller=controller, backend=backend, plots=False)
    s = result.summary
    assert s["max_position_error_m"] > 0.3  # it did start far off
    assert s["passed"], s["criteria"]
    assert s["settle_time_s"] is not None and s["settle_time_s"] < level.criteria.settle_after_s
    # chattering: after settling the wheels move no more than the reference needs
    c = result.sim.log.columns()
    after = c["t"] >= level.criteria.settle_after_s
    ref = reference_columns(result)
    spec = level.robot
    need_l = (ref["u_d"] - spec.half_gauge_m * ref["r_d"]) / spec.wheel_radius_m
    for cmd, need in ((c["wl_cmd"], need_l),):
        seconds = c["t"][after][-1] - c["t"][after][0]
        tv_cmd = np.sum(np.abs(np.diff(cmd[after]))) / seconds
        tv_need = np.sum(np.abs(np.diff(need[after]))) / seconds
        assert tv_cmd <= tv_need + 0.2  # [rad/s per s]


@pytest.mark.parametrize("controller", ["smc1-paper", "smc2"])
def test_printed_mapping_cannot_recover_from_the_large_circle_error(controller: str) -> None:
    """Recorded in docs/reproduction.md: U = sqrt(u^2 + v^2) >= 0 cannot back up, so when
    the reference is behind (e1 > 0) these laws drive away from it instead of waiting."""
    level = load_level(LEVELS / "paper-circle-large-error.toml")
    result = run_level(level, controller=controller, backend="physics", plots=False)
    assert result.summary["final_position_error_m"] > 0.3
    assert not result.summary["passed"]


@pytest.mark.parametrize("path", shipped_level_paths(), ids=lambda p: p.stem)
@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_every_controller_on_every_level(controller: str, path: Path, tmp_path: Path) -> None:
    level = load_level(path)
    result = run_level(
        level,
        controller=controller,
        backend="physics",
        duration_s=4.0,
        out_dir=tmp_path,
        plots=False,
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["error"] is None
    assert summary["controller"] == controller
    assert summary["control_steps"] == 4 * 50
    log = result.sim.log.array()
    assert np.all(np.isfinite(log))
    for key in ("max_position_error_m", "rms_position_error_m", "final_position_error_m"):
        assert math.isfinite(summary[key])
    assert isinstance(summary["passed"], bool)
