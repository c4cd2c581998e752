"""Monte Carlo sweeps: one level and controller over seeds, randomisations and grids.

``skidsteer sweep LEVEL --controller NAME`` runs every combination of

- a *grid* (``--grid KEY=v1,v2,...``, repeatable): KEY is a dotted level path, as for
  ``--set`` (``robot.mu_lat``, ``stones.0.x_m``), or ``param.NAME`` for a controller
  parameter; the grids' Cartesian product is swept;
- *seeds* (``--seeds N``: N consecutive seeds from ``--first-seed``, default the level's).
  The seed is the run's seed (the kinematic backend draws x_ICRv from it, eq. 17) and
  also drives the *randomisation* (``--randomize``), applied as level overrides:

  =====================  ===========================================================
  ``start_xy_m=S``       start x and y each get Gaussian noise of std S [m] (clipped
                         into the arena)
  ``start_theta_deg=S``  start heading gets Gaussian noise of std S [deg]
  ``mu_scale=S``         robot.mu_long and robot.mu_lat are both scaled by one factor
                         drawn uniformly from ``[1 - S, 1 + S]`` [-]
  ``stone_jitter_m=S``   every stone's x and y get Gaussian noise of std S [m]
                         (clipped into the arena)
  =====================  ===========================================================

  A bare name takes the default amount (``RANDOMIZE_OPTIONS``); the randomisation applies
  on top of the grid point (``mu_scale`` scales a gridded ``robot.mu_lat``). Each option draws from
  its own stream, ``default_rng([seed, RANDOMIZE_SALT, option index])``, so enabling one
  option does not change another's draws, and the same seed always gives the same
  level. Every row records the overrides it used (column ``overrides``): ``skidsteer run
  LEVEL --seed N --set ...`` with them repeats the run exactly.

Runs go to worker processes (``--workers K``, ``concurrent.futures``; forked on Linux
while the sweep runs no thread, else spawned: the worker functions are spawn-safe) or to
a Ray cluster (``--executor ray [--ray-address ADDR]``, the optional
``ray`` extra). With ``--batch N`` (physics backend) a worker steps up to N runs of one grid
point together in one pymunk space (``sandbox.tools.batch``): the same rows, in less time. The
executor is called ``--executor`` because ``--backend`` already names the simulation
backend (``physics`` or ``kinematic``).

Outputs in ``--out``: ``sweep.csv`` (one row per run, written as each run finishes, so an
interrupted sweep keeps every finished run), ``sweep.parquet`` (when pyarrow is
installed), ``sweep.json`` (the configuration and per-grid-point statistics) and
``errors.png`` (the distributions of the error figures). Exit code: 0 every run passed
its level's criteria, 1 some did not (or stopped on an error), 2 bad input, 130
interrupted (Ctrl-C).

The package, one module per concept: ``randomize`` (the seeded level randomisation),
``plan`` (grids, :class:`SweepConfig`, :class:`SweepJob` and :func:`plan_jobs`),
``execute`` (running the jobs: this process, worker processes or Ray; :func:`run_sweep`),
``outputs`` (the CSV rows, statistics, JSON, Parquet and the plot). The ``sweep``
subcommand is :mod:`sandbox.cli.sweep`; ``python -m sandbox.tools.sweep`` runs it on its own.
"""

from sandbox.tools.sweep.execute import (
    Rows,
    run_batch_jobs,
    run_job,
    run_sweep,
    run_task,
    start_method,
)
from sandbox.tools.sweep.outputs import (
    EXIT_INTERRUPTED,
    METRIC_COLUMNS,
    RUN_COLUMNS,
    CsvRows,
    SweepResult,
    columns,
    grid_label,
    plot_distributions,
    statistics,
    write_outputs,
    write_parquet,
)
from sandbox.tools.sweep.plan import (
    SweepConfig,
    SweepJob,
    grid_points,
    job_controller,
    job_level,
    job_params,
    make_tasks,
    parse_grid,
    plan_jobs,
    split_values,
)
from sandbox.tools.sweep.randomize import (
    RANDOMIZE_OPTIONS,
    RANDOMIZE_SALT,
    apply_overrides,
    check_randomize,
    parse_randomize,
    randomize_overrides,
    randomized_level,
)
from sandbox.world.errors import SweepError

__all__ = [
    "EXIT_INTERRUPTED",
    "METRIC_COLUMNS",
    "RANDOMIZE_OPTIONS",
    "RANDOMIZE_SALT",
    "RUN_COLUMNS",
    "CsvRows",
    "Rows",
    "SweepConfig",
    "SweepError",
    "SweepJob",
    "SweepResult",
    "apply_overrides",
    "check_randomize",
    "columns",
    "grid_label",
    "grid_points",
    "job_controller",
    "job_level",
    "job_params",
    "make_tasks",
    "parse_grid",
    "parse_randomize",
    "plan_jobs",
    "plot_distributions",
    "randomize_overrides",
    "randomized_level",
    "run_batch_jobs",
    "run_job",
    "run_sweep",
    "run_task",
    "split_values",
    "start_method",
    "statistics",
    "write_outputs",
    "write_parquet",
]
