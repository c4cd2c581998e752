"""Limits on the size of a run, checked before it starts.

A run that would take hours of wall time or fill the disk is refused up front with a
one-line error instead of running on. The limits are generous for the sandbox's use
(a 10 h simulated run at the default 50 Hz control and 500 Hz physics fits):

- ``MAX_PHYSICS_HZ``: the physics step rate [Hz];
- ``MAX_CONTROL_HZ``: the controller rate [Hz];
- ``MAX_CONTROL_STEPS``: control steps of one run, which is the number of log rows
  (about 450 bytes each in ``log.csv``, so at most about 1 GB of log);
- ``MAX_PHYSICS_STEPS``: physics steps of one run (about 15 min of wall time on one core
  at the physics backend's typical rate);
- ``MIN_MASS_KG`` .. ``MAX_MASS_KG`` and ``MIN_SIZE_M`` .. ``MAX_SIZE_M``: the robot's
  mass and its sizes (length, width, wheel radius, track gauge), the range the
  friction model and the explicit physics step are made for;
- ``MAX_MAGNITUDE``: the largest size of any number of a reference trajectory (metres,
  m/s, seconds, degrees): a course a million units across cannot be simulated;
- ``MAX_SEED``: the largest seed (seeds are recorded in JSON and Parquet as 64-bit
  integers).
"""

from __future__ import annotations

MAX_PHYSICS_HZ = 100_000.0
MAX_CONTROL_HZ = 10_000.0
MAX_CONTROL_STEPS = 2_000_000
MAX_PHYSICS_STEPS = 50_000_000
MAX_SEED = 2**63 - 1
MAX_MAGNITUDE = 1e6
MIN_MASS_KG, MAX_MASS_KG = 1e-3, 1e4
MIN_SIZE_M, MAX_SIZE_M = 1e-3, 10.0
LOG_ROW_BYTES = 450
"""A typical ``log.csv`` row [bytes], for the log size quoted in messages."""


def run_size_problem(duration_s: float, control_hz: float, physics_hz: float) -> str | None:
    """Why a run of ``duration_s`` at these rates is too large, or None when it is not.

    >>> run_size_problem(30.0, 50.0, 500.0) is None
    True
    >>> run_size_problem(1e9, 50.0, 500.0).split(",")[0]
    '5e+10 control steps (a log of about 2.25e+04 GB)'
    """
    control_steps = duration_s * control_hz
    physics_steps = duration_s * physics_hz
    if control_steps > MAX_CONTROL_STEPS:
        return (
            f"{control_steps:.3g} control steps (a log of about "
            f"{control_steps * LOG_ROW_BYTES / 1e9:.3g} GB), more than the limit of "
            f"{MAX_CONTROL_STEPS:,} (run length x control_hz)"
        )
    if physics_steps > MAX_PHYSICS_STEPS:
        return (
            f"{physics_steps:.3g} physics steps, more than the limit of "
            f"{MAX_PHYSICS_STEPS:,} (run length x physics_hz)"
        )
    return None
