"""The compiled physics step against the Python one it repeats (sandbox.backends.physics.kernel).

The backend runs the C step when the package was built and the Python functions of
``friction`` and ``motors`` otherwise; both must give the same bits, in every branch of
the step: flat ground, a track on a bump, terrain patches, a wall or rock touching, and a
saturated motor voltage.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sandbox.backends.physics import PhysicsBackend
from sandbox.backends.physics.kernel import COMPILED
from sandbox.world.errors import SandboxError
from sandbox.world.level import Level, validate_level
from sandbox.world.types import Pose, WheelSpeeds

pytestmark = pytest.mark.skipif(not COMPILED, reason="the compiled step is not built")

BUMP = {"kind": "bump", "x_m": 0.75, "y_m": 1.05, "radius_m": 0.02, "height_m": 0.005}
ROCK = {"kind": "rock", "x_m": 0.75, "y_m": 1.0, "radius_m": 0.05, "mass_kg": 0.3}


def level(**fields: Any) -> Level:
    data: dict[str, Any] = {
        "name": "kernel",
        "start": {"x_m": 0.55, "y_m": 1.0, "theta_deg": 0.0},
        "trajectory": {"kind": "line", "start_m": [0.0, 0.0]},
        "timing": {"physics_hz": 200.0},
    }
    data.update(fields)
    return validate_level(data)


def commands(n: int) -> list[WheelSpeeds]:
    """Forward with a slow weave, then a hard turn, then beyond the top speed."""
    out = []
    for i in range(n):
        weave = 0.8 * np.sin(0.05 * i)
        out.append(WheelSpeeds(4.0 + weave, 4.0 - weave))
    out += [WheelSpeeds(-6.0, 9.0)] * (n // 4) + [WheelSpeeds(1e3, -1e3)] * (n // 4)
    return out


def trace(backend: PhysicsBackend, n: int) -> tuple[bytes, int]:
    """Every number of the state and the wrench after each command, as float64 bytes."""
    rows = []
    for command in commands(n):
        backend.advance(command, 3)
        t, pose, twist, wheels = backend.state()
        rocks = [v for rock in backend.rock_poses() for v in rock]
        rows.append([t, *pose, *twist, *wheels, *backend.last_wrench, *rocks])
    return np.array(rows, dtype=np.float64).tobytes(), backend.contacts


CASES = {
    "flat ground": level(),
    "over a bump": level(stones=[BUMP]),
    "into a rock": level(stones=[ROCK]),
    "terrain patches": level(
        terrain=[
            {"points_m": [[0.6, 0.8], [1.0, 0.8], [1.0, 1.2], [0.6, 1.2]], "mu_long": 0.4},
        ]
    ),
    "saturated motors": level(robot={"battery_voltage_v": 3.0}),
}


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_and_python_steps_give_the_same_bits(name: str) -> None:
    lv = CASES[name]
    compiled = PhysicsBackend(lv, np.random.default_rng(0), compiled=True)
    python = PhysicsBackend(lv, np.random.default_rng(0), compiled=False)
    fast, touched = trace(compiled, 160)
    slow, touched_slow = trace(python, 160)
    assert touched == touched_slow
    # Compared as bytes: equal floats with different bits (-0.0) differ too.
    assert fast == slow
    if name == "into a rock":
        assert touched > 0  # the retake after a touch was exercised


def test_the_branches_are_reached() -> None:
    """The cases above do take the branches they are named after."""
    over = PhysicsBackend(CASES["over a bump"], np.random.default_rng(0), compiled=False)
    seen = False
    for command in commands(160):
        over.advance(command, 3)
        seen = seen or bool(over.contact_terms()[-1].push_x or over.contact_terms()[-1].push_y)
    assert seen  # a pivot with its jolt was among the contacts
    sat = PhysicsBackend(CASES["saturated motors"], np.random.default_rng(0), compiled=False)
    modes = set()
    for command in commands(160):
        sat.advance(command, 3)
        modes.add(sat._modes)
    assert any(m != (0.0, 0.0) for m in modes)


def test_reset_repeats_the_compiled_run() -> None:
    backend = PhysicsBackend(CASES["into a rock"], np.random.default_rng(0), compiled=True)
    first = trace(backend, 80)
    backend.reset(Pose(0.55, 1.0, 0.0))
    assert trace(backend, 80) == first


def test_asking_for_a_missing_compiled_step_is_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("sandbox.backends.physics.backend.COMPILED", False)
    with pytest.raises(SandboxError, match="compiled physics step"):
        PhysicsBackend(level(), np.random.default_rng(0), compiled=True)
