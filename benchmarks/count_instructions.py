"""Instruction counts of a whole run against the bare pymunk loop (noise-free ratio).

Wall-clock benchmarks on a shared machine drift by tens of per cent; valgrind's callgrind
counts instructions, which repeat exactly. Each case runs in its own process; the count of
an empty case (imports, level loading) is subtracted::

    python benchmarks/count_instructions.py paper-circle smc1

prints the instructions per physics step of the bare loop and of the run, and their ratio
(the speed goal: a sandbox step costs at most 2.4 bare steps).
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

STEPS = 30000

CASE = """
import sys, numpy as np
from sandbox.world.level import load_level
from sandbox.sim.runner import run_level
from sandbox.backends.physics import PhysicsBackend
from sandbox.world.types import Pose
mode, name = sys.argv[1], sys.argv[2]
level = load_level(f"levels/{name}.toml")
if mode == "bare":
    backend = PhysicsBackend(level, np.random.default_rng(0))
    body, step = backend._body, backend._space.step
    body.velocity, body.angular_velocity, mass = (0.2, 0.0), 0.4, body.mass
    for _ in range(30000):
        _p = body.position; vx, vy = body.velocity; _a = body.angle; w = body.angular_velocity
        body.force = (-mass * w * vy, mass * w * vx); body.torque = 0.0; step(0.002)
elif mode == "run":
    controller = sys.argv[3]
    params = ({"y_icr_left_m": 0.0598, "y_icr_right_m": -0.0598, "x_icr_v_m": 0.0011}
              if controller == "icr-smc" else None)  # skip the ICR identification
    assert run_level(level, controller=controller, params=params,
                     plots=False).summary["physics_steps"] == 30000
"""


def count(*args: str) -> int:
    """Instructions executed by one case, as callgrind counts them."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "case.py"
        script.write_text(CASE)
        proc = subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--callgrind-out-file={tmp}/out",
                sys.executable,
                str(script),
                *args,
            ],
            capture_output=True,
            text=True,
            check=True,
        )
    found = re.search(r"Collected : (\d+)", proc.stderr)
    assert found, proc.stderr
    return int(found.group(1))


def main() -> None:
    """Print instructions per step and the ratio for LEVEL CONTROLLER."""
    level, controller = sys.argv[1], sys.argv[2]
    empty = count("none", level)
    bare = (count("bare", level) - empty) / STEPS
    run = (count("run", level, controller) - empty) / STEPS
    print(
        f"{level} {controller}: bare {bare:,.0f} instructions/step, run {run:,.0f} "
        f"instructions/step, ratio {run / bare:.2f} (goal <= 2.4)"
    )


if __name__ == "__main__":
    main()
