"""Side-by-side comparison of controllers over levels (and seeds).

``compare`` runs every level x controller x seed, then writes ``comparison.md`` (one
table per level), ``comparison.json`` (every run's summary), one overlay plot per level
of every controller's errors over time (like the paper's Figs. 14-15), and optionally a
JUnit XML report with one test case per level x controller x seed.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sandbox.outputs.paths import safe_name
from sandbox.sim.runner import run_level
from sandbox.world.level import Level


@dataclass(frozen=True, slots=True)
class CompareRun:
    """One run of a comparison: its summary and the error traces for the overlay plot."""

    level: str
    controller: str
    seed: int
    summary: dict[str, Any]
    t: NDArray[np.float64]
    position_error: NDArray[np.float64]
    heading_error: NDArray[np.float64]


class CompareInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a comparison; ``runs`` holds the runs that finished."""

    def __init__(self, runs: list[CompareRun]) -> None:
        super().__init__(f"{len(runs)} runs finished")
        self.runs = runs


TABLE_COLUMNS: tuple[tuple[str, str, float], ...] = (
    ("max_position_error_m", "max err [cm]", 100.0),
    ("rms_position_error_m", "rms err [cm]", 100.0),
    ("max_position_error_after_settle_m", "max err after settle [cm]", 100.0),
    ("rms_heading_error_rad", "rms heading [deg]", math.degrees(1.0)),
    ("settle_time_s", "settle time [s]", 1.0),
    ("control_effort_rad2ps2", "effort [(rad/s)^2]", 1.0),
    ("chattering_radps2", "chattering [rad/s^2]", 1.0),
)


def compare(
    levels: Sequence[tuple[Level, str]],
    controllers: Sequence[str],
    *,
    backend: str = "physics",
    seeds: Sequence[int] | None = None,
    params: dict[str, Any] | None = None,
    progress: bool = True,
) -> list[CompareRun]:
    """Run every (level, controller, seed); ``levels`` pairs a level with its file name.

    ``seeds`` None runs each level's own seed once. ``params`` apply to every controller
    (a parameter one controller does not know is an error for that controller).

    Raises:
        CompareInterrupted: SIGINT or SIGTERM; it carries the runs that finished.
    """
    from tqdm import tqdm

    jobs = [
        (level, path, name, seed)
        for level, path in levels
        for name in controllers
        for seed in (seeds if seeds is not None else [level.seed])
    ]
    runs: list[CompareRun] = []
    with tqdm(total=len(jobs), unit="run", disable=None if progress else True) as bar:
        try:
            for level, path, name, seed in jobs:
                bar.set_description(f"{level.name} {name} s{seed}")
                result = run_level(
                    level,
                    controller=name,
                    params=params,
                    backend=backend,
                    seed=seed,
                    plots=False,
                    level_file=path,
                )
                cols = result.sim.log.columns()
                runs.append(
                    CompareRun(
                        level.name,
                        name,
                        seed,
                        result.summary,
                        np.array(cols["t"]),
                        np.hypot(cols["e1"], cols["e2"]),
                        np.array(cols["e3"]),
                    )
                )
                bar.update(1)
        except KeyboardInterrupt:
            raise CompareInterrupted(runs) from None
    return runs


def _fmt(value: Any, scale: float) -> str:
    if value is None:
        return "never" if scale == 1.0 else "n/a"
    return f"{value * scale:.3g}" if abs(value * scale) < 1000 else f"{value * scale:.0f}"


def _mean(values: list[Any]) -> float | None:
    clean = [v for v in values if v is not None]
    if len(clean) < len(values) or not clean:
        return None
    return float(np.mean(clean))


def _worst(values: list[Any]) -> float | None:
    """The largest value (every table column is worse when larger); None if any is None."""
    if not values or any(v is None for v in values):
        return None
    return float(max(values))


def comparison_markdown(runs: Sequence[CompareRun], backend: str, command: str) -> str:
    """``comparison.md``: one table per level; with several seeds, mean and worst of each."""
    lines = [f"# Controller comparison ({backend} backend)", "", f"Regenerate: `{command}`", ""]
    for level in dict.fromkeys(r.level for r in runs):
        level_runs = [r for r in runs if r.level == level]
        seeds = sorted({r.seed for r in level_runs})
        several = len(seeds) > 1
        lines.append(f"## {level}")
        lines.append("")
        if several:
            lines.append(
                f"Seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} runs each): each cell is "
                "the mean over the seeds, then the worst seed in brackets; 'passed' "
                "counts the runs that passed."
            )
            lines.append("")
        header = ["controller", *(label for _, label, _ in TABLE_COLUMNS), "passed"]
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "---|" * len(header))
        for name in dict.fromkeys(r.controller for r in level_runs):
            mine = [r for r in level_runs if r.controller == name]
            cells = [name]
            for key, _, scale in TABLE_COLUMNS:
                values = [r.summary.get(key) for r in mine]
                cell = _fmt(_mean(values), scale)
                if several:
                    cell += f" ({_fmt(_worst(values), scale)})"
                cells.append(cell)
            passed = sum(bool(r.summary["passed"]) for r in mine)
            cells.append(f"{passed}/{len(mine)}" if len(mine) > 1 else ("yes" if passed else "NO"))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        lines.append(f"![errors]({safe_name(level)}-errors.png)")
        lines.append("")
    crashed = [r for r in runs if r.summary.get("error")]
    if crashed:
        lines += ["## Runs that stopped on an error", ""]
        lines += [
            f"- {r.level} {r.controller} seed {r.seed}: {r.summary['error']}" for r in crashed
        ]
        lines.append("")
    return "\n".join(lines)


def plot_overlays(runs: Sequence[CompareRun], out_dir: Path) -> list[Path]:
    """One figure per level: every controller's position and heading errors over time.

    One colour per controller. With several seeds every seed is a thin line of its
    controller's colour and the median over the seeds a thick one, which carries the
    legend entry; so the legend names each colour once, whatever the number of seeds.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for level in dict.fromkeys(r.level for r in runs):
        fig = overlay_figure(level, [r for r in runs if r.level == level])
        path = out_dir / f"{safe_name(level)}-errors.png"
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths


def overlay_figure(level: str, level_runs: Sequence[CompareRun]) -> Any:
    """The overlay figure of one level's runs (a matplotlib Figure; see plot_overlays)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = [f"C{i}" for i in range(10)]  # the default cycle
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 5.8), dpi=110, sharex=True)
    for i, name in enumerate(dict.fromkeys(r.controller for r in level_runs)):
        mine = [r for r in level_runs if r.controller == name]
        colour = colours[i % len(colours)]
        if len(mine) == 1:
            run = mine[0]
            ax1.plot(run.t, 100 * run.position_error, lw=1.1, color=colour, label=name)
            ax2.plot(run.t, np.degrees(run.heading_error), lw=1.0, color=colour)
            continue
        for run in mine:
            ax1.plot(run.t, 100 * run.position_error, lw=0.5, alpha=0.35, color=colour)
            ax2.plot(run.t, np.degrees(run.heading_error), lw=0.5, alpha=0.35, color=colour)
        n = min(len(r.t) for r in mine)  # a run that stopped early is shorter
        t = mine[0].t[:n]
        pos = np.median([r.position_error[:n] for r in mine], axis=0)
        head = np.median([r.heading_error[:n] for r in mine], axis=0)
        ax1.plot(
            t,
            100 * pos,
            lw=1.4,
            color=colour,
            label=f"{name} (median of {len(mine)} seeds; thin: each seed)",
        )
        ax2.plot(t, np.degrees(head), lw=1.2, color=colour)
    ax1.set_ylabel("position error [cm]")
    ax1.set_yscale("symlog", linthresh=1.0)
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8, loc="upper right")
    ax1.set_title(f"{level}: tracking errors", fontsize=10)
    ax2.set_ylabel("heading error [deg]")
    ax2.set_xlabel("time [s]")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def junit_xml(runs: Sequence[CompareRun], backend: str) -> str:
    """A JUnit report: a test suite per level, a test case per controller x seed."""
    root = ET.Element("testsuites", name="skidsteer compare")
    for level in dict.fromkeys(r.level for r in runs):
        mine = [r for r in runs if r.level == level]
        failures = sum(not r.summary["passed"] for r in mine)
        suite = ET.SubElement(
            root, "testsuite", name=level, tests=str(len(mine)), failures=str(failures)
        )
        for run in mine:
            case = ET.SubElement(
                suite,
                "testcase",
                classname=f"{backend}.{level}",
                name=f"{run.controller}[seed={run.seed}]",
                time=f"{run.summary['wall_time_s']:.3f}",
            )
            if not run.summary["passed"]:
                failed = [
                    f"{k} = {c['value']} > {c['limit']}"
                    for k, c in run.summary["criteria"].items()
                    if not c["passed"]
                ]
                message = run.summary.get("error") or "; ".join(failed) or "failed"
                ET.SubElement(case, "failure", message=message)
    return ET.tostring(root, encoding="unicode")


def write_comparison(
    runs: Sequence[CompareRun],
    out_dir: Path,
    backend: str,
    command: str,
    junit: Path | None = None,
    *,
    plots: bool = True,
) -> list[Path]:
    """Write comparison.md, comparison.json, the overlay plots and the JUnit report."""
    out_dir.mkdir(parents=True, exist_ok=True)
    md = out_dir / "comparison.md"
    md.write_text(comparison_markdown(runs, backend, command), encoding="utf-8")
    js = out_dir / "comparison.json"
    js.write_text(
        json.dumps(
            {"backend": backend, "command": command, "runs": [r.summary for r in runs]}, indent=2
        )
        + "\n",
        encoding="utf-8",
    )
    files = [md, js, *(plot_overlays(runs, out_dir) if plots and runs else [])]
    if junit is not None:
        junit.parent.mkdir(parents=True, exist_ok=True)
        junit.write_text(junit_xml(runs, backend) + "\n", encoding="utf-8")
        files.append(junit)
    return files
