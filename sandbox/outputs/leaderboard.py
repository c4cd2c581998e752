"""The leaderboard: every controller on every level, scored against Kanayama's law.

Score. For each level L and controller C, m(C, L) is C's RMS position error on L, the
mean over the seeds; the level's *ratio* is m(C, L) / m(kanayama, L), so 1 is Kanayama's
tracking, 0.5 half its error. A controller's score is the mean of its ratios over the
levels (lower is better). Every level counts alike whatever its size, and the score reads
as "so many times Kanayama's error on a typical level".

Ranking. Controllers are ranked by the number of runs that failed (did not meet their
level's pass criteria, or stopped on an error), fewest first, then by score: a
controller that fails a level ranks below every controller that fails none, however
well it tracks elsewhere. A level on which a run stopped on an error has no ratio for
that controller (the run counts as failed).

Outputs: ``leaderboard.md`` (the ranked table and the RMS error of every controller on
every level), ``leaderboard.json`` (the standings and every run's figures) and
``leaderboard-heatmap.png`` (the ratios, controller x level, failed cells marked).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

REFERENCE = "kanayama"
"""The controller every ratio is taken against."""


@dataclass(frozen=True, slots=True)
class BoardRun:
    """One run's figures: which level, controller and seed; its RMS error; pass/fail."""

    level: str
    controller: str
    seed: int
    rms_position_error_m: float | None
    max_position_error_after_settle_m: float | None
    passed: bool
    error: str | None


@dataclass(frozen=True, slots=True)
class Standing:
    """A controller's place on the board.

    Attributes:
        rank: 1 for the best.
        controller: the controller's name or spec.
        score: mean over levels of the RMS-error ratio to the reference (None: no level
            had a ratio).
        runs: runs on the board.
        failed: runs that did not pass.
        ratios: level -> ratio (None where a run stopped on an error).
        rms_m: level -> mean RMS position error over the seeds [m].
        failed_levels: level -> runs failed on it.
    """

    rank: int
    controller: str
    score: float | None
    runs: int
    failed: int
    ratios: dict[str, float | None]
    rms_m: dict[str, float | None]
    failed_levels: dict[str, int]


def _mean_rms(runs: Sequence[BoardRun]) -> float | None:
    values = [r.rms_position_error_m for r in runs]
    clean = [v for v in values if v is not None and math.isfinite(v)]
    if not clean or len(clean) < len(values) or any(r.error for r in runs):
        return None
    return sum(clean) / len(clean)


def standings(runs: Sequence[BoardRun], reference: str = REFERENCE) -> list[Standing]:
    """Score and rank every controller of ``runs`` (module docstring)."""
    levels = list(dict.fromkeys(r.level for r in runs))
    controllers = list(dict.fromkeys(r.controller for r in runs))
    base: dict[str, float | None] = {
        lv: _mean_rms([r for r in runs if r.level == lv and r.controller == reference])
        for lv in levels
    }
    unranked = []
    for name in controllers:
        mine = [r for r in runs if r.controller == name]
        rms = {lv: _mean_rms([r for r in mine if r.level == lv]) for lv in levels}
        ratios: dict[str, float | None] = {}
        for lv in levels:
            ref, value = base[lv], rms[lv]
            ratios[lv] = value / ref if value is not None and ref else None
        known = [v for v in ratios.values() if v is not None]
        failed_levels = {lv: sum(not r.passed for r in mine if r.level == lv) for lv in levels}
        unranked.append(
            (
                name,
                sum(known) / len(known) if known else None,
                len(mine),
                sum(failed_levels.values()),
                ratios,
                rms,
                failed_levels,
            )
        )
    unranked.sort(key=lambda s: (s[3], math.inf if s[1] is None else s[1], s[0]))
    return [Standing(i + 1, *entry) for i, entry in enumerate(unranked)]


def _ratio(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def leaderboard_markdown(
    board: Sequence[Standing],
    runs: Sequence[BoardRun],
    *,
    backend: str,
    seeds: int,
    command: str,
    heatmap: str | None = "leaderboard-heatmap.png",
) -> str:
    """``leaderboard.md``: the ranking, the score's definition, the per-level errors."""
    levels = list(dict.fromkeys(r.level for r in runs))
    lines = [
        "# Leaderboard",
        "",
        f"{len(levels)} levels x {len(board)} controllers x {seeds} seed(s) on the {backend} "
        f"backend ({len(runs)} runs). Regenerate with `{command}`.",
        "",
        f"**Score**: on each level, the controller's RMS position error (mean over the "
        f"seeds) divided by `{REFERENCE}`'s on that level; the score is the mean of these "
        f"ratios over the levels, so `{REFERENCE}` scores 1.00 and lower is better. "
        "**Ranking**: fewest failed runs first (a run fails when it misses its level's "
        "pass criteria or stops on an error), then the score; so a controller that fails "
        "a level ranks below every one that fails none.",
        "",
        "| rank | controller | score | runs passed | best level (ratio) | worst level (ratio) |",
        "|---|---|---|---|---|---|",
    ]
    for s in board:
        known = {lv: v for lv, v in s.ratios.items() if v is not None}
        best = min(known, key=lambda lv: known[lv]) if known else None
        worst = max(known, key=lambda lv: known[lv]) if known else None
        lines.append(
            f"| {s.rank} | `{s.controller}` | {_ratio(s.score)} | {s.runs - s.failed}/{s.runs} "
            f"| {best or 'n/a'} ({_ratio(known.get(best or ''))}) "
            f"| {worst or 'n/a'} ({_ratio(known.get(worst or ''))}) |"
        )
    lines += [
        "",
        "## RMS position error per level [cm]",
        "",
        "Mean over the seeds; a cross marks a level with a failed run (with the count when "
        "several seeds failed); n/a: a run stopped on an error.",
        "",
        "| controller | " + " | ".join(levels) + " |",
        "|---|" + "---|" * len(levels),
    ]
    for s in board:
        cells = []
        for lv in levels:
            value = s.rms_m[lv]
            text = "n/a" if value is None else f"{100 * value:.2f}"
            failed = s.failed_levels[lv]
            if failed:
                text += " ✗" if failed == 1 else f" ✗{failed}"
            cells.append(text)
        lines.append(f"| `{s.controller}` | " + " | ".join(cells) + " |")
    if heatmap:
        lines += ["", f"![RMS error relative to {REFERENCE}]({heatmap})"]
    lines.append("")
    return "\n".join(lines)


def plot_heatmap(board: Sequence[Standing], path: Path) -> Path:
    """Controller x level heatmap of the ratios (log colour scale), failed cells marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import LogNorm

    levels = list(board[0].ratios) if board else []
    data = np.array(
        [[np.nan if s.ratios[lv] is None else s.ratios[lv] for lv in levels] for s in board],
        dtype=float,
    )
    fig, ax = plt.subplots(
        figsize=(max(5.0, 2.5 + 0.75 * len(levels)), 1.8 + 0.42 * len(board)), dpi=110
    )
    cmap = matplotlib.colormaps["RdYlGn_r"].with_extremes(bad="0.75")
    image = ax.imshow(
        np.ma.masked_invalid(data), cmap=cmap, aspect="auto", norm=LogNorm(vmin=0.1, vmax=10.0)
    )
    for i, s in enumerate(board):
        for j, lv in enumerate(levels):
            value = s.ratios[lv]
            text = "n/a" if value is None else (f"{value:.2f}" if value < 10 else f"{value:.0f}")
            if s.failed_levels[lv]:
                text += "\n✗"
            ax.text(j, i, text, ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(levels)), levels, rotation=40, ha="right", fontsize=8)
    ax.set_yticks(range(len(board)), [f"{s.rank}. {s.controller}" for s in board], fontsize=8)
    ax.set_title(
        f"RMS position error / {REFERENCE}'s\n(✗: a failed run; rows in rank order)", fontsize=9
    )
    fig.colorbar(image, ax=ax, shrink=0.8, label="ratio [-]")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_leaderboard(
    runs: Sequence[BoardRun],
    out_dir: Path,
    *,
    backend: str,
    seeds: int,
    command: str,
    plots: bool = True,
) -> tuple[list[Standing], list[Path]]:
    """Write leaderboard.md, leaderboard.json and the heatmap; return the standings too."""
    out_dir.mkdir(parents=True, exist_ok=True)
    board = standings(runs)
    heatmap = out_dir / "leaderboard-heatmap.png"
    md = out_dir / "leaderboard.md"
    md.write_text(
        leaderboard_markdown(
            board,
            runs,
            backend=backend,
            seeds=seeds,
            command=command,
            heatmap=heatmap.name if plots else None,
        ),
        encoding="utf-8",
    )
    js = out_dir / "leaderboard.json"
    payload: Mapping[str, Any] = {
        "backend": backend,
        "seeds": seeds,
        "command": command,
        "reference": REFERENCE,
        "standings": [asdict(s) for s in board],
        "runs": [asdict(r) for r in runs],
    }
    js.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    files = [md, js]
    if plots and board:
        files.append(plot_heatmap(board, heatmap))
    return board, files
