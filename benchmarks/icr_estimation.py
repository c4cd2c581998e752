"""Online ICR estimation on the terrain levels: ``icr-adaptive`` against ``icr-smc``.

For each terrain level and sensor, three controllers run the whole level:

- ``icr-smc``: the ICRs identified once, on the robot's own floor (the start terrain);
- ``icr-adaptive``: the same law, the ICRs estimated online by its EKF;
- an oracle: ``icr-smc`` handed, at every control step, the ICRs identified beforehand
  on the floor under the robot and for the direction it turns. No estimator can beat
  it by knowing the ICRs better, so its error is the part that knowing them cannot
  remove (the jolt of a floor change, the sensor).

Tracking table: the maximum and RMS position error after settling [mm], and the RMS
error on each floor [mm]. Estimate table: at the end of every stay on a floor that lasts
at least ``MIN_STAY_S``, the mean of the estimates over the stay's last second against
``skidsteer identify`` on that floor for that turn direction (``identify`` prints both
directions; the symmetric fit that ``icr-smc`` uses averages them), the error in per cent
of |y_ICR|. The figure shows the estimates over time with the identified values::

    python benchmarks/icr_estimation.py                  # the Markdown tables
    python benchmarks/icr_estimation.py --json           # the numbers
    python benchmarks/icr_estimation.py --figure docs/img/icr-estimation.png

The tables and the figure are quoted in ``docs/reproduction.md``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from controllers import Controller, make_controller
from controllers.icr import IcrSmc
from sandbox.sim.runner import run_level
from sandbox.tools.identify import fits_by_turn_direction, identify_icr
from sandbox.world.level import Level, load_level
from sandbox.world.shipped import resolve_level
from sandbox.world.terrain import TerrainMap
from sandbox.world.types import Observation, WheelSpeeds

LEVELS = ("terrain-circle", "terrain-figure-eight")
SENSORS: dict[str, tuple[list[str], dict[str, Any]]] = {
    "true pose": ([], {}),
    "webcam": (
        [
            "sensor.kind=vision",
            'sensor.camera.preset="webcam"',
            "sensor.camera.latency_compensation=true",
        ],
        {"icr_walk": 0.003, "pose_std_m": 0.002, "heading_std_rad": 0.02},
    ),
    "webcam, pose filter": (
        [
            "sensor.kind=vision",
            'sensor.camera.preset="webcam"',
            'sensor.estimator="ekf"',
        ],
        {"icr_walk": 0.003, "pose_std_m": 0.002, "heading_std_rad": 0.02},
    ),
}
"""Sensor name -> (level overrides, ``icr-adaptive`` parameters). The webcam is the
paper's (noise, JPEG, rolling shutter, lens terms the calibration cannot fit, one frame of
latency at 15 fps), its latency predicted away by extrapolation or by the pose filter
(wheel odometry fused with the delayed frames, ``docs/vision.md``). Its errors are larger
than the true pose's and drift with the position, so the ICR filter is told so (2 mm,
0.02 rad) and its ICRs take a slower random walk."""

MIN_STAY_S = 4.0
"""Shortest stay on a floor whose final estimates are scored [s]."""

Icr = tuple[float, float, float]
Array = NDArray[np.float64]


def floor_levels(level: Level) -> dict[str, Level]:
    """One level per floor: the robot's own ground and each patch's values on its robot."""
    floors = {"start floor": level}
    robot = level.robot
    for i, patch in enumerate(level.terrain):
        update = {
            key: value
            for key in ("mu_long", "mu_lat", "rolling_resistance")
            if (value := getattr(patch, key)) is not None
        }
        floors[patch.name or f"patch {i}"] = level.model_copy(
            update={"robot": robot.model_copy(update=update), "terrain": []}
        )
    return floors


def identified(level: Level) -> dict[str, dict[str, Icr]]:
    """Per floor: the symmetric fit and the left- and right-turn fits (y_l, y_r, x_v) [m]."""
    out: dict[str, dict[str, Icr]] = {}
    for name, floor in floor_levels(level).items():
        fit = identify_icr(floor)
        fits = {"both": fit, **fits_by_turn_direction(fit)}
        out[name] = {k: (f.y_icr_left_m, f.y_icr_right_m, f.x_icr_v_m) for k, f in fits.items()}
    return out


class Oracle(IcrSmc):
    """``icr-smc`` told the identified ICRs of the floor under its pose and of its turn."""

    def __init__(self, level: Level, icrs: dict[str, dict[str, Icr]]) -> None:
        super().__init__()
        self._terrain = TerrainMap.from_level(level)
        self._names = list(floor_levels(level))
        self._icrs = icrs

    def control(self, obs: Observation) -> WheelSpeeds:
        index = int(self._terrain.patch_index(np.array([[obs.pose.x, obs.pose.y]]))[0])
        turn = "left" if obs.reference.r_d >= 0.0 else "right"
        self._icr = self._icrs[self._names[index + 1]][turn]
        return super().control(obs)


@dataclass
class Run:
    """One run's log columns of interest."""

    t: Array
    error: Array
    floor: NDArray[np.intp]
    yaw_ref: Array
    estimates: Array | None  # (n, 3): y_l, y_r, x_v


def run(level: Level, controller: str | Controller) -> Run:
    sim = run_level(level, controller=controller, plots=False).sim
    cols = list(sim.log.columns())
    a = sim.log.array()

    def col(name: str) -> Array:
        return a[:, cols.index(name)]

    xy = np.column_stack([col("x"), col("y")])
    floor = TerrainMap.from_level(level).patch_index(xy)
    est = None
    if "icr_y_left" in cols:
        est = np.column_stack([col("icr_y_left"), col("icr_y_right"), col("icr_x_v")])
    error = np.hypot(col("x") - col("x_ref"), col("y") - col("y_ref"))
    yaw_ref = np.gradient(np.unwrap(col("theta_ref")), col("t"))
    return Run(col("t"), error, floor, yaw_ref, est)


def stays(r: Run) -> list[tuple[int, int]]:
    """[start, end) row ranges of constant floor and turn direction."""
    key = r.floor * 2 + (r.yaw_ref < 0.0)
    cuts = [0, *(np.flatnonzero(np.diff(key)) + 1).tolist(), len(key)]
    return list(itertools.pairwise(cuts))


def evaluate(
    name: str, sensors: list[str] | None = None, params: dict[str, Any] | None = None
) -> dict[str, Any]:
    level = load_level(resolve_level(name))
    icrs = identified(level)
    floors = list(icrs)
    settle = level.criteria.settle_after_s
    out: dict[str, Any] = {"level": name, "identified": icrs, "sensors": {}}
    for sensor in sensors or list(SENSORS):
        sets, sensor_params = SENSORS[sensor]
        lv = load_level(resolve_level(name), sets)
        rows: dict[str, Any] = {}
        runs = {
            "icr-smc": run(lv, "icr-smc"),
            "icr-adaptive": run(
                lv, make_controller("icr-adaptive", {**sensor_params, **(params or {})})
            ),
            "oracle": run(lv, Oracle(lv, icrs)),
        }
        for ctrl, r in runs.items():
            after = r.t >= settle
            per_floor = {
                floors[i + 1]: 1e3 * float(np.sqrt(np.mean(r.error[after & (r.floor == i)] ** 2)))
                for i in range(-1, len(floors) - 1)
                if (after & (r.floor == i)).any()
            }
            rows[ctrl] = {
                "max_after_settle_mm": 1e3 * float(r.error[after].max()),
                "rms_after_settle_mm": 1e3 * float(np.sqrt(np.mean(r.error[after] ** 2))),
                "rms_per_floor_mm": per_floor,
            }
        adaptive = runs["icr-adaptive"]
        assert adaptive.estimates is not None
        scored = []
        for start, end in stays(adaptive):
            t0, t1 = adaptive.t[start], adaptive.t[end - 1]
            if t1 - t0 < MIN_STAY_S:
                continue
            last = (adaptive.t >= t1 - 1.0) & (adaptive.t <= t1)
            last[:start] = False
            mean = adaptive.estimates[last].mean(axis=0)
            floor = floors[int(adaptive.floor[start]) + 1]
            turn = "right" if adaptive.yaw_ref[start] < 0.0 else "left"
            ref = icrs[floor][turn]
            scored.append(
                {
                    "floor": floor,
                    "turn": turn,
                    "from_s": float(t0),
                    "to_s": float(t1),
                    "estimate_m": mean.tolist(),
                    "identified_m": list(ref),
                    "y_left_error_pct": 100.0 * abs(mean[0] - ref[0]) / abs(ref[0]),
                    "y_right_error_pct": 100.0 * abs(mean[1] - ref[1]) / abs(ref[1]),
                    "x_v_error_mm": 1e3 * abs(mean[2] - ref[2]),
                }
            )
        out["sensors"][sensor] = {"tracking": rows, "stays": scored}
        out["sensors"][sensor]["_series"] = adaptive
    return out


def markdown(results: list[dict[str, Any]]) -> str:
    lines = [
        "| level | sensor | controller | max after settle [mm] | RMS after settle [mm] "
        "| RMS per floor [mm] |",
        "|---|---|---|---|---|---|",
    ]
    for res in results:
        for sensor, data in res["sensors"].items():
            for ctrl, row in data["tracking"].items():
                floors = ", ".join(f"{k} {v:.2f}" for k, v in row["rms_per_floor_mm"].items())
                lines.append(
                    f"| {res['level']} | {sensor} | {ctrl} | {row['max_after_settle_mm']:.2f} "
                    f"| {row['rms_after_settle_mm']:.2f} | {floors} |"
                )
    lines += [
        "",
        "| level | sensor | floor, turn | stay [s] | estimate y_l, y_r, x_v [mm] "
        "| identified [mm] | error y_l, y_r [%] |",
        "|---|---|---|---|---|---|---|",
    ]
    for res in results:
        for sensor, data in res["sensors"].items():
            for s in data["stays"]:
                est = ", ".join(f"{1e3 * v:+.1f}" for v in s["estimate_m"])
                ref = ", ".join(f"{1e3 * v:+.1f}" for v in s["identified_m"])
                lines.append(
                    f"| {res['level']} | {sensor} | {s['floor']}, {s['turn']} "
                    f"| {s['from_s']:.1f}-{s['to_s']:.1f} | {est} | {ref} "
                    f"| {s['y_left_error_pct']:.1f}, {s['y_right_error_pct']:.1f} |"
                )
    return "\n".join(lines)


def figure(results: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 1, figsize=(9, 3.2 * len(results)), squeeze=False)
    for ax, res in zip(axes[:, 0], results, strict=True):
        r: Run = res["sensors"]["true pose"]["_series"]
        assert r.estimates is not None
        floors = list(res["identified"])
        for k, (label, colour) in enumerate((("y_ICRl", "C0"), ("y_ICRr", "C1"))):
            ax.plot(r.t, 1e3 * np.abs(r.estimates[:, k]), colour, label=f"|{label}| estimated")
            ident = np.array(
                [
                    abs(res["identified"][floors[f + 1]]["right" if w < 0 else "left"][k])
                    for f, w in zip(r.floor, r.yaw_ref, strict=True)
                ]
            )
            ax.plot(r.t, 1e3 * ident, colour, ls="--", lw=1, label=f"|{label}| identified")
        on_patch = r.floor >= 0
        ax.fill_between(
            r.t,
            0,
            1,
            where=on_patch,
            transform=ax.get_xaxis_transform(),
            color="0.85",
            label="on a patch",
        )
        ax.set_title(f"{res['level']}: icr-adaptive's estimates (true pose)")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("[mm]")
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print the numbers as JSON")
    parser.add_argument("--figure", type=Path, help="also draw the estimates to this PNG")
    parser.add_argument("--level", action="append", choices=LEVELS, help="only this level")
    parser.add_argument("--sensor", action="append", choices=list(SENSORS), help="only this")
    parser.add_argument(
        "--param",
        "-p",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an icr-adaptive parameter (JSON value)",
    )
    args = parser.parse_args(argv)
    params = {k: json.loads(v) for k, v in (p.split("=", 1) for p in args.param)}
    results = [evaluate(name, args.sensor, params) for name in args.level or LEVELS]
    if args.figure:
        figure(results, args.figure)
    for res in results:
        for data in res["sensors"].values():
            del data["_series"]
    if args.json:
        print(json.dumps(results, indent=2, default=float))
    else:
        print(markdown(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
