"""A sweep's outputs: the CSV rows, per-grid-point statistics, JSON, Parquet and the plot.

``sweep.csv`` (one row per run, written as each run finishes), ``sweep.json`` (the
configuration and :func:`statistics`), ``sweep.parquet`` (when pyarrow is installed) and
``errors.png`` (:func:`plot_distributions`).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandbox.tools.sweep.plan import SweepConfig

if TYPE_CHECKING:  # numpy and the level schema load only when a sweep runs (CLI start-up)
    from sandbox.world.level import Level

METRIC_COLUMNS = (
    "max_position_error_m",
    "rms_position_error_m",
    "max_position_error_after_settle_m",
    "rms_position_error_after_settle_m",
    "final_position_error_m",
    "max_heading_error_rad",
    "rms_heading_error_rad",
    "settle_time_s",
    "control_effort_rad2ps2",
    "chattering_radps2",
    "contact_steps",
    "simulated_s",
    "wall_time_s",
)
"""Summary figures copied into each row (``sandbox.sim.runner.make_summary``)."""

RUN_COLUMNS = (
    "start_x_m",
    "start_y_m",
    "start_theta_deg",
    "mu_long",
    "mu_lat",
    "x_icr_v_m",
)
"""Per-run inputs recorded in each row (after the grid and the randomisation)."""

EXIT_INTERRUPTED = 130
"""Exit code of an interrupted sweep (Ctrl-C)."""


@dataclass
class SweepResult:
    """The rows of the runs that finished (sorted by run number) and the sweep's outputs."""

    config: SweepConfig
    rows: list[dict[str, Any]]
    total: int
    interrupted: bool
    wall_time_s: float
    files: list[Path] = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        """0 all passed, 1 some failed, 130 interrupted."""
        if self.interrupted:
            return EXIT_INTERRUPTED
        return 0 if all(r.get("passed") for r in self.rows) else 1


# ---------------------------------------------------------------------------- the rows


def columns(config: SweepConfig) -> list[str]:
    """The CSV columns, in order."""
    return [
        "run",
        "seed",
        *config.grid,
        *RUN_COLUMNS,
        *METRIC_COLUMNS,
        "passed",
        "error",
        "overrides",
    ]


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return value


class CsvRows:
    """``sweep.csv``: the header at once, then a row per finished run, each flushed at once.

    So an interrupted sweep keeps every finished run on disk.

    Args:
        path: the file (created, or truncated).
        names: the columns, in order (:func:`columns`).
    """

    def __init__(self, path: Path, names: Sequence[str]) -> None:
        self.names = list(names)
        self._handle = path.open("w", newline="", encoding="utf-8")
        self._writer = csv.DictWriter(self._handle, fieldnames=self.names, extrasaction="ignore")
        self._writer.writeheader()
        self._handle.flush()

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row (missing columns empty, floats as ``repr``) and flush."""
        self._writer.writerow({k: _cell(row.get(k)) for k in self.names})
        self._handle.flush()

    def close(self) -> None:
        """Close the file."""
        self._handle.close()

    @staticmethod
    def rewrite(path: Path, names: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
        """Write the whole table again from ``rows``, through a temporary file replaced at once.

        After an interrupt: the signal may have come between a finished run joining the
        sweep's rows and its line reaching the file, so the file is made to hold exactly
        the finished runs that the summary counts.
        """
        tmp = path.with_name(path.name + ".tmp")
        table = CsvRows(tmp, names)
        for row in rows:
            table.write(row)
        table.close()
        tmp.replace(path)


# -------------------------------------------------------------------------- statistics


def grid_label(row: Mapping[str, Any], keys: Sequence[str]) -> str:
    """A grid point as ``key=value`` pairs ('' without a grid)."""
    return " ".join(f"{k}={row.get(k)}" for k in keys)


def statistics(result: SweepResult) -> list[dict[str, Any]]:
    """Per grid point: run count, pass rate and the error figures' distribution."""
    import numpy as np

    keys = list(result.config.grid)
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in result.rows:
        groups.setdefault(grid_label(row, keys), []).append(row)
    stats = []
    for label, rows in groups.items():
        entry: dict[str, Any] = {
            "grid": {k: rows[0].get(k) for k in keys},
            "label": label,
            "runs": len(rows),
            "passed": sum(bool(r.get("passed")) for r in rows),
            "errors": sum(bool(r.get("error")) for r in rows),
        }
        for metric in (
            "max_position_error_after_settle_m",
            "rms_position_error_m",
            "rms_heading_error_rad",
            "settle_time_s",
        ):
            values = np.array([r[metric] for r in rows if r.get(metric) is not None], float)
            entry[metric] = (
                None
                if values.size == 0
                else {
                    "mean": float(values.mean()),
                    "median": float(np.median(values)),
                    "p95": float(np.percentile(values, 95)),
                    "max": float(values.max()),
                    "n": int(values.size),
                }
            )
        stats.append(entry)
    return stats


# ------------------------------------------------------------------------------ files


def write_outputs(result: SweepResult, base: Level, out: Path) -> list[Path]:
    """sweep.json, sweep.parquet (with pyarrow) and errors.png; sweep.csv is already there."""
    config = result.config
    files = [out / "sweep.csv"]
    summary = {
        "level": base.name,
        "level_file": config.level_file,
        "controller": config.controller,
        "backend": config.backend,
        "executor": config.executor,
        "workers": config.workers,
        "batch": config.batch,
        "seeds": config.seeds,
        "first_seed": base.seed if config.first_seed is None else config.first_seed,
        "grid": config.grid,
        "randomize": config.randomize,
        "params": config.params,
        "overrides": config.overrides,
        "runs_planned": result.total,
        "runs_finished": len(result.rows),
        "runs_passed": sum(bool(r.get("passed")) for r in result.rows),
        "runs_with_error": sum(bool(r.get("error")) for r in result.rows),
        "interrupted": result.interrupted,
        "wall_time_s": result.wall_time_s,
        "groups": statistics(result),
    }
    path = out / "sweep.json"
    path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    files.append(path)
    parquet = write_parquet(result.rows, columns(config), out / "sweep.parquet")
    if parquet is not None:
        files.append(parquet)
    if config.plots and result.rows and not result.interrupted:  # stop at once
        files.append(plot_distributions(result, out / "errors.png"))
    return files


def write_parquet(
    rows: Sequence[Mapping[str, Any]], names: Sequence[str], path: Path
) -> Path | None:
    """Write the rows as Parquet if pyarrow is importable; None if it is not."""
    try:
        import pyarrow as pa  # type: ignore[import-untyped, unused-ignore]
        import pyarrow.parquet as pq  # type: ignore[import-untyped, unused-ignore]
    except ImportError:
        return None
    data = {name: [row.get(name) for row in rows] for name in names}
    # A column may mix types (a grid over strings and numbers): store such ones as text.
    arrays = {}
    for name, values in data.items():
        try:
            arrays[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            arrays[name] = pa.array([None if v is None else str(v) for v in values])
    pq.write_table(pa.table(arrays), path)
    return path


def plot_distributions(result: SweepResult, path: Path) -> Path:
    """Box plots (one per grid point) with every run's value: position and heading errors."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(result.config.grid)
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in result.rows:
        groups.setdefault(grid_label(row, keys) or "all runs", []).append(row)
    panels = (
        ("max_position_error_after_settle_m", "max position error after settle [cm]", 100.0),
        ("rms_position_error_m", "RMS position error [cm]", 100.0),
        ("rms_heading_error_rad", "RMS heading error [deg]", math.degrees(1.0)),
    )
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4.4), dpi=110)
    rng = np.random.default_rng(0)  # jitter of the dots only
    for ax, (metric, label, scale) in zip(axes, panels, strict=True):
        data = [
            np.array([r[metric] * scale for r in rows if r.get(metric) is not None])
            for rows in groups.values()
        ]
        positions = np.arange(1, len(data) + 1)
        non_empty = [d if d.size else np.array([np.nan]) for d in data]
        ax.boxplot(non_empty, positions=positions, widths=0.5, showfliers=False)
        for x, values in zip(positions, data, strict=True):
            ax.plot(
                x + rng.uniform(-0.15, 0.15, values.size),
                values,
                ".",
                alpha=0.5,
                ms=4,
                color="tab:blue",
            )
        ax.set_xticks(
            positions,
            list(groups),
            rotation=30 if len(groups) > 1 else 0,
            ha="right" if len(groups) > 1 else "center",
            fontsize=7,
        )
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
    level = Path(result.config.level_file).stem
    fig.suptitle(
        f"{level}, {result.config.controller}, {result.config.backend}: {len(result.rows)} runs",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
