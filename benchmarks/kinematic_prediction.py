"""How well the kinematic backend, fed the identified ICRs, predicts the physics.

For each level: identify the ICRs at the level's reference speeds (``skidsteer
identify LEVEL``), then run 10 s open loop (``-c feedforward``) on both backends and
print the largest distance between the two true paths [mm]::

    python benchmarks/kinematic_prediction.py paper-circle figure-eight
"""

from __future__ import annotations

import sys

import numpy as np

from sandbox.sim.runner import run_level
from sandbox.tools.identify import identify_icr
from sandbox.world.level import load_level
from sandbox.world.shipped import resolve_level

DURATION_S = 10.0


def gap_mm(name: str, overrides: list[str] | None = None) -> float:
    """Largest distance [mm] between the physics and the ICR-fed kinematic path."""
    level = load_level(resolve_level(name), overrides or [])
    fit = identify_icr(level)
    kin = level.model_copy(
        update={
            "kinematic": level.kinematic.model_copy(
                update={
                    "x_icr_v_m": fit.x_icr_v_m,
                    "y_icr_left_m": fit.y_icr_left_m,
                    "y_icr_right_m": fit.y_icr_right_m,
                }
            )
        }
    )
    paths = []
    for backend, lv in (("physics", level), ("kinematic", kin)):
        sim = run_level(
            lv, controller="feedforward", backend=backend, duration_s=DURATION_S, plots=False
        ).sim
        cols = list(sim.log.columns())
        paths.append(sim.log.array()[:, [cols.index("x"), cols.index("y")]])
    return float(1e3 * np.hypot(*(paths[0] - paths[1]).T).max())


def main(argv: list[str]) -> int:
    """Print one line per level."""
    for name in argv or ["paper-circle", "figure-eight"]:
        print(f"{name}: {gap_mm(name):.2f} mm")
        print(f"{name} (CoM 1 cm ahead): {gap_mm(name, ['robot.com_offset_x_m=0.01']):.2f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
