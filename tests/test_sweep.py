"""Sweeps: grids, seeded randomisation, parallel runs, outputs, interruption, Ray."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from sandbox.cli.sweep import main
from sandbox.sim.runner import run_level
from sandbox.tools.sweep import (
    EXIT_INTERRUPTED,
    RANDOMIZE_OPTIONS,
    SweepConfig,
    SweepError,
    apply_overrides,
    check_randomize,
    grid_points,
    parse_grid,
    parse_randomize,
    randomize_overrides,
    run_sweep,
    split_values,
)
from sandbox.world.errors import LevelError, SandboxError
from sandbox.world.level import load_level
from tests.conftest import LEVELS, ROOT

CIRCLE = str(LEVELS / "paper-circle.toml")
STONES = str(LEVELS / "paper-circle-stones.toml")
VOLATILE = {"wall_time_s"}


def stable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


# --------------------------------------------------------------------------- parsing


def test_split_and_parse_grid() -> None:
    assert split_values("1,2, 3") == ["1", "2", "3"]
    assert split_values('[0.1, 0.2],"a,b"') == ["[0.1, 0.2]", '"a,b"']
    grid = parse_grid(["robot.mu_lat=0.6,0.8", "param.k0=1,2,3"])
    assert grid == {"robot.mu_lat": ["0.6", "0.8"], "param.k0": ["1", "2", "3"]}
    points = grid_points(grid)
    assert len(points) == 6 and points[1] == {"robot.mu_lat": "0.6", "param.k0": "2"}
    assert grid_points({}) == [{}]
    for bad in (["robot.mu_lat"], ["=1,2"], ["a=1", "a=2"], ["a="], ["param.=1"]):
        with pytest.raises(SweepError):
            parse_grid(bad)


def test_parse_randomize() -> None:
    assert parse_randomize(["start_xy_m=0.1", "mu_scale"]) == {
        "start_xy_m": 0.1,
        "mu_scale": RANDOMIZE_OPTIONS["mu_scale"][0],
    }
    with pytest.raises(SweepError, match="did you mean 'mu_scale'"):
        parse_randomize(["mu_scal=0.1"])
    with pytest.raises(SweepError, match="expected a number"):
        parse_randomize(["mu_scale=lots"])
    with pytest.raises(SweepError, match="below 1"):
        check_randomize({"mu_scale": 1.5})
    with pytest.raises(SweepError, match=">= 0"):
        check_randomize({"start_xy_m": -1.0})


# ---------------------------------------------------------------------- randomisation


def test_randomisation_is_deterministic_and_per_option() -> None:
    level = load_level(STONES)
    options = {"start_xy_m": 0.05, "start_theta_deg": 10.0, "mu_scale": 0.2, "stone_jitter_m": 0.02}
    a = randomize_overrides(level, 7, options)
    assert a == randomize_overrides(level, 7, options)
    assert a != randomize_overrides(level, 8, options)
    keys = [item.partition("=")[0] for item in a]
    assert keys[:5] == [
        "start.x_m",
        "start.y_m",
        "start.theta_deg",
        "robot.mu_long",
        "robot.mu_lat",
    ]
    assert len(keys) == 5 + 2 * len(level.stones)
    # each option has its own stream: dropping one leaves the others' draws alone
    only_mu = randomize_overrides(level, 7, {"mu_scale": 0.2})
    assert only_mu == a[3:5]
    randomized = apply_overrides(level, a)
    factor = randomized.robot.mu_long / level.robot.mu_long
    assert 0.8 <= factor <= 1.2
    assert math.isclose(randomized.robot.mu_lat / level.robot.mu_lat, factor)
    assert randomized.stones[0].x_m != level.stones[0].x_m


def test_randomised_start_stays_in_the_arena() -> None:
    # the robot's half-diagonal: sqrt(0.09^2 + 0.055^2) = 0.1055 m; a start in the corner
    level = apply_overrides(load_level(CIRCLE), ["start.x_m=0.11", "start.y_m=2.59"])
    margin = 0.5 * math.hypot(level.robot.length_m, level.robot.width_m)
    for seed in range(20):
        # every randomised start validates (its footprint clears the walls) and keeps
        # the half-diagonal from them
        lv = apply_overrides(level, randomize_overrides(level, seed, {"start_xy_m": 0.5}))
        assert margin <= lv.start.x_m <= lv.arena.width_m - margin
        assert margin <= lv.start.y_m <= lv.arena.height_m - margin


# ------------------------------------------------------------------------------ runs


def config(tmp_path: Path | None, **kwargs: Any) -> SweepConfig:
    base: dict[str, Any] = dict(
        level_file=CIRCLE,
        controller="kanayama",
        seeds=3,
        backend="kinematic",
        duration_s=12.0,
        out_dir=tmp_path,
    )
    base.update(kwargs)
    return SweepConfig(**base)


def test_sweep_writes_rows_table_parquet_and_plot(tmp_path: Path) -> None:
    cfg = config(
        tmp_path,
        grid={"param.kx": ["0.5", "2.0"], "trajectory.speed_mps": ["0.1"]},
        randomize={"start_xy_m": 0.03},
    )
    result = run_sweep(cfg)
    assert result.total == 6 and len(result.rows) == 6 and not result.interrupted
    assert [r["run"] for r in result.rows] == list(range(6))
    with (tmp_path / "sweep.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 6
    assert {r["param.kx"] for r in rows} == {"0.5", "2.0"}
    assert all(r["error"] == "" for r in rows)
    # the kinematic backend draws x_ICRv from the seed
    assert len({r["x_icr_v_m"] for r in rows}) == 3
    summary = json.loads((tmp_path / "sweep.json").read_text())
    assert summary["runs_finished"] == 6 and len(summary["groups"]) == 2
    assert summary["groups"][0]["rms_position_error_m"]["n"] == 3
    assert (tmp_path / "errors.png").stat().st_size > 0
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(tmp_path / "sweep.parquet")
    assert table.num_rows == 6 and "rms_position_error_m" in table.column_names
    assert result.exit_code in (0, 1)


def test_a_row_is_reproduced_by_run_with_its_overrides(tmp_path: Path) -> None:
    cfg = config(
        None,
        seeds=2,
        randomize={"start_xy_m": 0.05, "start_theta_deg": 20.0},
        grid={"param.ky": ["16"]},
        first_seed=5,
    )
    row = run_sweep(cfg).rows[1]
    level = load_level(CIRCLE, row["overrides"].split())
    again = run_level(
        level,
        controller="kanayama",
        params={"ky": 16},
        backend="kinematic",
        seed=row["seed"],
        duration_s=12.0,
        plots=False,
    )
    assert row["seed"] == 6
    assert again.summary["rms_position_error_m"] == row["rms_position_error_m"]
    assert again.summary["max_heading_error_rad"] == row["max_heading_error_rad"]


@pytest.mark.parametrize("method", [None, "spawn"])
def test_two_workers_give_the_same_rows_as_one(method: str | None) -> None:
    one = run_sweep(
        config(None, seeds=4, randomize={"mu_scale": 0.1}, backend="physics", duration_s=3.0)
    )
    two = run_sweep(
        config(
            None,
            seeds=4,
            randomize={"mu_scale": 0.1},
            backend="physics",
            duration_s=3.0,
            workers=2,
            start_method=method,
        )
    )
    assert stable(one.rows) == stable(two.rows)


@pytest.mark.parametrize("workers", [1, 2])
def test_batched_sweep_gives_the_same_rows(workers: int) -> None:
    kwargs: dict[str, Any] = dict(
        level_file=STONES,
        seeds=5,
        backend="physics",
        duration_s=12.0,
        randomize={"start_xy_m": 0.03, "mu_scale": 0.1, "stone_jitter_m": 0.02},
        grid={"param.ky": ["16", "25"]},
    )
    plain = run_sweep(config(None, **kwargs))
    batched = run_sweep(config(None, batch=3, workers=workers, **kwargs))
    assert stable(plain.rows) == stable(batched.rows)


def test_batched_sweep_runs_what_the_explicit_step_refused(tmp_path: Path) -> None:
    # mu up to 1.65 at the default rate: the explicit friction step refused some of these
    # runs; the implicit one runs them all, batched exactly as one by one.
    cfg = config(
        tmp_path,
        seeds=6,
        backend="physics",
        duration_s=1.0,
        batch=4,
        logs=True,
        overrides=["robot.mu_lat=1.1", "robot.mu_long=1.1"],
        randomize={"mu_scale": 0.5},
    )
    result = run_sweep(cfg)
    plain = run_sweep(
        config(
            None,
            seeds=6,
            backend="physics",
            duration_s=1.0,
            overrides=["robot.mu_lat=1.1", "robot.mu_long=1.1"],
            randomize={"mu_scale": 0.5},
        )
    )
    assert stable(result.rows) == stable(plain.rows)
    assert not any(r["error"] for r in result.rows)
    assert all((tmp_path / "runs" / f"{r['run']:05d}" / "log.csv").is_file() for r in result.rows)


def test_batch_needs_the_physics_backend() -> None:
    with pytest.raises(SweepError, match="physics backend"):
        run_sweep(config(None, batch=4))


def test_file_controller_in_worker_processes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(ROOT)
    cfg = config(
        tmp_path,
        controller="examples/my_controller.py:MyController",
        seeds=2,
        workers=2,
        grid={"param.lookahead_s": ["0.5", "1.5"]},
    )
    result = run_sweep(cfg)
    assert len(result.rows) == 4
    assert all(r["error"] is None for r in result.rows), result.rows


def test_high_friction_runs_are_rows_without_errors() -> None:
    # Friction scales the explicit step could not take now run: every row has figures.
    cfg = config(
        None,
        seeds=6,
        backend="physics",
        duration_s=1.0,
        overrides=["robot.mu_lat=1.1", "robot.mu_long=1.1"],
        randomize={"mu_scale": 0.5},
    )
    result = run_sweep(cfg)
    assert len(result.rows) == 6
    assert not any(r["error"] for r in result.rows)
    assert len({r["max_position_error_m"] for r in result.rows}) == 6  # six frictions


def test_bad_input_fails_before_any_run(tmp_path: Path) -> None:
    with pytest.raises(LevelError, match=r"robot\.mass_kg"):
        run_sweep(config(tmp_path, grid={"robot.mass_kg": ["0.5", "-1"]}))
    with pytest.raises(SandboxError, match="parameter 'kz'"):
        run_sweep(config(tmp_path, grid={"param.kz": ["1"]}))
    with pytest.raises(SandboxError, match="did you mean 'kanayama'"):
        run_sweep(config(tmp_path, controller="kanayma"))
    with pytest.raises(SweepError, match="--seeds"):
        run_sweep(config(tmp_path, seeds=0))
    assert not (tmp_path / "sweep.csv").exists()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["paper-circle", "-c", "kanayama", "--randomize", "mu_scael"], "did you mean 'mu_scale'"),
        (
            ["paper-circle", "-c", "kanayama", "--grid", "robot.mas_kg=1"],
            "robot.mas_kg: unknown key",
        ),
        (["paper-circle", "-c", "nope.py:X"], "no such file"),
        (["no-such-level"], "no such level file"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(
    args: list[str], expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main([*args, "--out", str(tmp_path), "-q"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0]


def test_cli_sweep(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        [
            "paper-circle",
            "-c",
            "kanayama",
            "--seeds",
            "2",
            "--backend",
            "kinematic",
            "--duration",
            "12",
            "--grid",
            "param.kx=1,2",
            "--randomize",
            "start_xy_m=0.01",
            "--workers",
            "2",
            "--out",
            str(tmp_path),
            "--no-plots",
        ]
    )
    out = capsys.readouterr().out
    assert code in (0, 1)
    assert "param.kx=1" in out and "runs passed" in out
    assert len((tmp_path / "sweep.csv").read_text().splitlines()) == 5
    assert not (tmp_path / "errors.png").exists()


def test_interrupt_keeps_finished_rows(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sandbox.tools.sweep",
            "paper-circle",
            "-c",
            "kanayama",
            "--seeds",
            "400",
            "--backend",
            "kinematic",
            "--duration",
            "20",
            "--workers",
            "2",
            "-q",
            "--out",
            str(tmp_path),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, MPLBACKEND="Agg"),
    )
    csv_path = tmp_path / "sweep.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if csv_path.exists() and len(csv_path.read_text().splitlines()) >= 4:
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert "interrupted" in err and "runs finished" in err
    lines = csv_path.read_text().splitlines()
    assert 4 <= len(lines) < 401
    summary = json.loads((tmp_path / "sweep.json").read_text())
    assert summary["interrupted"] is True
    assert summary["runs_finished"] == len(lines) - 1


def test_ray_executor_matches_local() -> None:
    ray = pytest.importorskip("ray")
    local = run_sweep(config(None, seeds=4, randomize={"start_xy_m": 0.02}))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = run_sweep(config(None, seeds=4, randomize={"start_xy_m": 0.02}, executor="ray"))
    finally:
        ray.shutdown()
    assert stable(local.rows) == stable(remote.rows)
