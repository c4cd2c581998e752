"""Measure the vision figures quoted in docs/vision.md (about 2-4 minutes).

Run from the repository's root: ``python examples/vision_figures.py``. Every case is the
shipped ``paper-circle-vision`` level (60 s, the webcam preset) with ``--set`` overrides,
on the physics backend, seed 0; a table is printed with, per case:

- ``rms_est`` / ``max_est``: the estimate the controller saw against the truth [mm];
- ``track``: the largest tracking error after the level's settling time [mm];
- ``gap``: the largest estimate error from the start of a dropout to 0.5 s after it [mm];
- ``valid``: the fraction of control steps whose last measurement was valid;
- ``flips``: control steps at which a measurement was accepted with its heading more than
  pi / 2 from the truth (an accepted heading flip).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from sandbox.sim.runner import run_level
from sandbox.world.level import load_level

LEVEL = Path("levels/paper-circle-vision.toml")
HAND = 'sensor.camera.occluders=[{kind="hand", size_m=[0.15, 0.15], t_start_s=30.0, t_end_s=31.0}]'
COVER = 'sensor.camera.occluders=[{kind="plate_cover", fraction=0.35}]'
EKF = 'sensor.estimator="ekf"'

CASES: list[tuple[str, str | None, list[str]]] = [
    ("ideal camera, no filter (before)", None, ['sensor.camera.preset="ideal"']),
    ("webcam, no filter", None, []),
    ("webcam, EKF", None, [EKF]),
    ("webcam, EKF, icr-smc", "icr-smc", [EKF]),
    ("webcam, EKF, icr-smc, 1 s hand at 30 s", "icr-smc", [EKF, HAND]),
    ("webcam, noise_sigma = 80, no filter", None, ["sensor.camera.noise_sigma=80"]),
    ("webcam, noise_sigma = 80, EKF", None, ["sensor.camera.noise_sigma=80", EKF]),
    ("webcam, 35 % of the plate covered, no filter", None, [COVER]),
    ("webcam, 35 % of the plate covered, EKF", None, [COVER, EKF]),
]


def main() -> None:
    """Run every case and print the table."""
    print(
        f"{'case':46s} {'rms_est':>8s} {'max_est':>8s} {'track':>8s} {'gap':>6s} "
        f"{'valid':>6s} {'flips':>5s} passed"
    )
    for name, controller, sets in CASES:
        level = load_level(LEVEL, sets)
        result = run_level(level, controller=controller, plots=False)
        s = result.summary
        c = result.sim.log.columns()
        err = np.hypot(c["x_est"] - c["x"], c["y_est"] - c["y"])
        gap = (c["t"] >= 30.0) & (c["t"] < 31.5)
        gap_text = f"{1e3 * err[gap].max():6.2f}" if any("hand" in x for x in sets) else "     -"
        heading = np.abs(np.remainder(c["theta_est"] - c["theta"] + math.pi, 2 * math.pi) - math.pi)
        flips = int(np.sum((c["accepted"] > 0) & (heading > 0.5 * math.pi)))
        print(
            f"{name:46s} {1e3 * s['rms_vision_position_error_m']:8.2f} "
            f"{1e3 * s['max_vision_position_error_m']:8.2f} "
            f"{1e3 * s['max_position_error_after_settle_m']:8.2f} {gap_text} "
            f"{c['valid'].mean():6.3f} {flips:5d} {s['passed']}"
        )


if __name__ == "__main__":
    main()
