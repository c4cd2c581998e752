"""Plots of a run: the path in the arena and the errors over time.

The path plot is like the paper's Figs. 5-13, the error plot like Figs. 14-15.
Headless (the Agg backend); matplotlib only.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon, Rectangle

from sandbox.sim.simulation import Simulation
from sandbox.world.level import Bump, Level, Rock
from sandbox.world.terrain import patch_label, patch_tint
from sandbox.world.types import Pose


def draw_arena(ax: Axes, level: Level, rocks_now: list[Pose] | None = None) -> None:
    """The arena, its terrain patches, bumps and rocks.

    Patches are tinted by friction and labelled for the legend, bumps hatched, rocks grey
    with their final place dashed.
    """
    arena = level.arena
    for i, patch in enumerate(level.terrain):
        tint = patch_tint(patch, level.robot)
        edge = tuple(0.7 * c for c in tint)
        ax.add_patch(
            Polygon(
                patch.points_m,
                closed=True,
                fc=tint,
                ec=edge,
                lw=0.8,
                zorder=0.5,
                label=patch_label(patch, level.robot, i),
            )
        )
    ax.add_patch(Rectangle((0, 0), arena.width_m, arena.height_m, fill=False, lw=2.0, ec="0.2"))
    rocks = [s for s in level.stones if isinstance(s, Rock)]
    for stone in level.stones:
        if isinstance(stone, Bump):
            ax.add_patch(
                Circle(
                    (stone.x_m, stone.y_m),
                    stone.radius_m,
                    fc="#e8d9a8",
                    ec="#9c8a4a",
                    hatch="///",
                    lw=0.8,
                    label="_bump",
                )
            )
    for i, rock in enumerate(rocks):
        ax.add_patch(Circle((rock.x_m, rock.y_m), rock.radius_m, fc="0.55", ec="0.25"))
        if rocks_now is not None and i < len(rocks_now):
            now = rocks_now[i]
            if math.hypot(now.x - rock.x_m, now.y - rock.y_m) > 1e-3:
                ax.add_patch(Circle((now.x, now.y), rock.radius_m, fill=False, ec="0.25", ls="--"))


def robot_outline(pose: Pose, length: float, width: float) -> list[tuple[float, float]]:
    """Corners of the robot's footprint at ``pose`` [m], nose first."""
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    pts = [
        (0.5 * length, 0.0),
        (0.5 * length * 0.7, 0.5 * width),
        (-0.5 * length, 0.5 * width),
        (-0.5 * length, -0.5 * width),
        (0.5 * length * 0.7, -0.5 * width),
    ]
    return [(pose.x + c * x - s * y, pose.y + s * x + c * y) for x, y in pts]


def plot_trajectory(sim: Simulation, summary: dict[str, Any], path: Path) -> Path:
    """Reference and robot path in the arena with stones, start and end: ``trajectory.png``."""
    level = sim.level
    cols = sim.log.columns()
    fig, ax = plt.subplots(figsize=(6.4, 6.8), dpi=110)
    draw_arena(ax, level, sim.backend.rock_poses())
    ax.plot(cols["x_ref"], cols["y_ref"], "--", color="tab:blue", lw=1.4, label="reference")
    ax.plot(cols["x"], cols["y"], "-", color="tab:red", lw=1.4, label="robot (true)")
    if level.sensor.kind != "truth":
        ax.plot(cols["x_est"], cols["y_est"], ".", color="tab:orange", ms=1.5, label="estimate")
    spec = level.robot
    start = Pose(cols["x"][0], cols["y"][0], cols["theta"][0])
    end = sim.state.pose
    for pose, colour, label in ((start, "tab:green", "start"), (end, "tab:red", "end")):
        ax.add_patch(
            Polygon(
                robot_outline(pose, spec.length_m, spec.width_m),
                closed=True,
                fc=colour,
                alpha=0.35,
                ec=colour,
                label=label,
            )
        )
    ax.set_aspect("equal")
    pad = 0.1
    ax.set_xlim(-pad, level.arena.width_m + pad)
    ax.set_ylim(-pad, level.arena.height_m + pad)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    verdict = "passed" if summary["passed"] else "FAILED"
    ax.set_title(
        f"{level.name}: {summary['controller']} on {summary['backend']} ({verdict})\n"
        f"max error after {level.criteria.settle_after_s:g} s: "
        f"{_cm(summary.get('max_position_error_after_settle_m'))}",
        fontsize=10,
    )
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_errors(sim: Simulation, summary: dict[str, Any], path: Path) -> Path:
    """Position and heading errors over time: ``errors.png``."""
    level = sim.level
    cols = sim.log.columns()
    t = cols["t"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 5.6), dpi=110, sharex=True)
    ax1.plot(
        t,
        100 * (cols["e1"] ** 2 + cols["e2"] ** 2) ** 0.5,
        color="k",
        lw=1.3,
        label="position error",
    )
    ax1.plot(t, 100 * cols["e1"], color="tab:blue", lw=0.9, alpha=0.8, label="e1 (along)")
    ax1.plot(t, 100 * cols["e2"], color="tab:orange", lw=0.9, alpha=0.8, label="e2 (across)")
    limit = level.criteria.max_position_error_after_settle_m
    if limit is not None:
        ax1.hlines(
            100 * limit,
            level.criteria.settle_after_s,
            t[-1],
            colors="tab:red",
            linestyles=":",
            label="pass limit",
        )
    ax1.axvline(level.criteria.settle_after_s, color="0.5", lw=0.8, ls="--")
    ax1.set_ylabel("error [cm]")
    ax1.legend(fontsize=8, loc="upper right")
    ax1.grid(alpha=0.3)
    ax2.plot(
        t,
        [math.degrees(v) for v in cols["e3"]],
        color="tab:purple",
        lw=1.2,
        label="heading error e3",
    )
    ax2.axvline(level.criteria.settle_after_s, color="0.5", lw=0.8, ls="--")
    ax2.set_ylabel("heading error [deg]")
    ax2.set_xlabel("time [s]")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="upper right")
    ax1.set_title(f"{level.name}: {summary['controller']} on {summary['backend']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_extras(sim: Simulation, summary: dict[str, Any], path: Path) -> Path:
    """The controller's own log columns over time: ``controller.png``.

    A column ``name`` with a companion ``name_var`` (its variance) is drawn with a band of
    two standard deviations; every column gets its own panel.
    """
    cols = sim.log.columns()
    names = [
        n for n in sim.log.extra_names if not (n.endswith("_var") and n[:-4] in sim.log.extra_names)
    ]
    t = cols["t"]
    fig, axes = plt.subplots(
        len(names), 1, figsize=(7.0, 1.8 + 1.6 * len(names)), dpi=110, sharex=True, squeeze=False
    )
    for ax, name in zip(axes[:, 0], names, strict=True):
        ax.plot(t, cols[name], color="tab:blue", lw=1.2, label=name)
        var = cols.get(f"{name}_var")
        if var is not None:
            std = np.sqrt(np.maximum(var, 0.0))
            ax.fill_between(
                t,
                cols[name] - 2 * std,
                cols[name] + 2 * std,
                color="tab:blue",
                alpha=0.2,
                lw=0,
                label="+-2 sigma",
            )
        label = sim.log.extra_labels.get(name, name)
        ax.set_ylabel("\n".join(textwrap.wrap(label, 18)), fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(
        f"{sim.level.name}: {summary['controller']} on {summary['backend']}, controller state",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _cm(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.2f} cm"
