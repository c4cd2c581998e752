"""The simulation, runner and controllers never import pygame."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import ROOT

CODE = """
import sys
sys.modules["pygame"] = None  # any `import pygame` now raises ImportError
import controllers, sandbox.sim.simulation, sandbox.sim.runner, sandbox.cli.main
import sandbox.backends.physics, sandbox.backends.kinematic, sandbox.tools.identify
import sandbox.outputs.plots, sandbox.outputs.compare
import sandbox.tools.sweep, sandbox.tools.batch, controllers.plugins, sandbox.outputs.video
import sandbox.sensing.vision.sensor, sandbox.sensing.vision.calibration, sandbox.gym
from controllers import CONTROLLERS, make_controller
for name in CONTROLLERS:
    make_controller(name)
from sandbox.world.level import load_level
from sandbox.sim.runner import run_level
run_level(load_level("levels/paper-line-stones.toml"), duration_s=1.0, plots=False)
print("ok")
"""


def test_simulation_runs_with_pygame_blocked() -> None:
    proc = subprocess.run(
        [sys.executable, "-c", CODE], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"
