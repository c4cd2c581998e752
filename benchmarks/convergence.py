"""Convergence of the physics step: physics rate x v_eps on an open-loop paper circle.

Each cell is the distance [mm] between the final pose of a 20 s ``feedforward`` run of
``paper-circle`` at that physics rate and v_eps and the final pose of the converged run
(8000 Hz, v_eps = 0.2 mm/s); the heading difference [deg] follows in brackets. The
output is the Markdown table quoted in ``docs/physics.md``::

    python benchmarks/convergence.py            # the table
    python benchmarks/convergence.py --json     # the numbers
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from sandbox.sim.runner import run_level
from sandbox.world.level import load_level
from sandbox.world.shipped import resolve_level

RATES_HZ = (50.0, 100.0, 250.0, 500.0, 1000.0)
EPSILONS_MPS = (0.015, 0.005, 0.001, 0.0005, 0.0002)
REFERENCE = (8000.0, 0.0002)
DURATION_S = 20.0


def final_pose(physics_hz: float, eps: float, level: str = "paper-circle") -> tuple[float, ...]:
    """Final true pose (x [m], y [m], theta [rad]) of the open-loop run."""
    lv = load_level(
        resolve_level(level),
        [f"timing.physics_hz={physics_hz}", f"robot.slip_epsilon_mps={eps}"],
    )
    result = run_level(lv, controller="feedforward", duration_s=DURATION_S, plots=False)
    state = result.sim.backend.state()
    return (state.pose.x, state.pose.y, state.pose.theta)


def table(level: str = "paper-circle") -> dict[str, object]:
    """Every cell's position error [mm] and heading error [deg] against the reference."""
    ref = final_pose(*REFERENCE, level=level)
    cells: dict[str, dict[str, float]] = {}
    for hz in RATES_HZ:
        for eps in EPSILONS_MPS:
            x, y, th = final_pose(hz, eps, level=level)
            cells[f"{hz:g}/{eps:g}"] = {
                "position_mm": 1e3 * math.hypot(x - ref[0], y - ref[1]),
                "heading_deg": math.degrees(abs(th - ref[2])),
            }
    return {"level": level, "duration_s": DURATION_S, "reference": list(REFERENCE), "cells": cells}


def markdown(data: dict[str, object]) -> str:
    """The table as Markdown: rows are physics rates, columns v_eps."""
    cells = data["cells"]
    assert isinstance(cells, dict)
    head = "| physics rate | " + " | ".join(f"v_eps {1e3 * e:g} mm/s" for e in EPSILONS_MPS)
    lines = [head + " |", "|---" * (len(EPSILONS_MPS) + 1) + "|"]
    for hz in RATES_HZ:
        row = [f"{hz:g} Hz"]
        for eps in EPSILONS_MPS:
            cell = cells[f"{hz:g}/{eps:g}"]
            row.append(f"{cell['position_mm']:.2f} mm ({cell['heading_deg']:.3f} deg)")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the table (or its JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the numbers as JSON")
    parser.add_argument("--level", default="paper-circle", help="shipped level name")
    args = parser.parse_args(argv)
    data = table(args.level)
    print(json.dumps(data, indent=2) if args.json else markdown(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
