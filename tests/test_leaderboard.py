"""The leaderboard's score and ranking, its command, and the comparison over seeds."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from sandbox.cli.main import main
from sandbox.outputs.compare import CompareRun, comparison_markdown, overlay_figure
from sandbox.outputs.leaderboard import BoardRun, standings


def run(
    level: str,
    controller: str,
    rms: float | None,
    passed: bool = True,
    seed: int = 0,
    error: str | None = None,
) -> BoardRun:
    return BoardRun(level, controller, seed, rms, None, passed, error)


def test_score_is_the_mean_ratio_to_kanayama_and_failures_rank_last() -> None:
    runs = [
        run("a", "kanayama", 0.02),
        run("b", "kanayama", 0.01),
        run("a", "good", 0.01),
        run("b", "good", 0.01),  # ratios 0.5 and 1.0
        run("a", "best-but-fails", 0.001),
        run("b", "best-but-fails", 0.001, passed=False),
        run("a", "crashes", None, passed=False, error="boom"),
        run("b", "crashes", 0.03),
    ]
    board = {s.controller: s for s in standings(runs)}
    assert board["kanayama"].score == pytest.approx(1.0)
    assert board["good"].score == pytest.approx(0.75)
    assert board["best-but-fails"].score == pytest.approx((0.05 + 0.1) / 2)
    assert board["crashes"].ratios == {"a": None, "b": pytest.approx(3.0)}
    order = [s.controller for s in sorted(board.values(), key=lambda s: s.rank)]
    assert order == ["good", "kanayama", "best-but-fails", "crashes"]


def test_seeds_are_averaged_before_the_ratio() -> None:
    runs = [
        run("a", "kanayama", 0.01, seed=0),
        run("a", "kanayama", 0.03, seed=1),
        run("a", "x", 0.01, seed=0),
        run("a", "x", 0.01, seed=1),
    ]
    board = {s.controller: s for s in standings(runs)}
    assert board["x"].score == pytest.approx(0.5)
    assert board["kanayama"].rms_m["a"] == pytest.approx(0.02)


def test_leaderboard_command_writes_a_ranked_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        [
            "leaderboard",
            "paper-line",
            "--controllers",
            "lqr",
            "--seeds",
            "2",
            "--duration",
            "2",
            "--workers",
            "2",
            "--out",
            str(tmp_path),
            "--quiet",
        ]
    )
    assert code == 1  # 2 s is shorter than the level's settle time: every run fails
    data = json.loads((tmp_path / "leaderboard.json").read_text())
    assert len(data["runs"]) == 2 * 2  # kanayama is always added, as the reference
    assert {s["controller"] for s in data["standings"]} == {"kanayama", "lqr"}
    ref = next(s for s in data["standings"] if s["controller"] == "kanayama")
    assert ref["score"] == pytest.approx(1.0)
    md = (tmp_path / "leaderboard.md").read_text()
    assert "| rank | controller | score |" in md and "`lqr`" in md
    assert (tmp_path / "leaderboard-heatmap.png").stat().st_size > 5_000


def test_leaderboard_rejects_bad_input_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["leaderboard", "--controllers", "nope", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "nope" in err and len(err.splitlines()) == 1
    assert main(["leaderboard", "--seeds", "0", "--quiet"]) == 2


def fake_run(controller: str, seed: int, scale: float) -> CompareRun:
    t = np.linspace(0.0, 1.0, 11)
    summary: dict[str, Any] = {
        "max_position_error_m": scale,
        "rms_position_error_m": scale / 2,
        "settle_time_s": None if scale > 2 else scale,
        "passed": True,
    }
    return CompareRun("lvl", controller, seed, summary, t, scale * (1 - t), 0.1 * t)


def test_overlay_legend_has_one_entry_per_controller_in_its_line_colour() -> None:
    runs = [fake_run(c, s, k * (s + 1)) for c, k in (("a", 0.01), ("b", 0.02)) for s in range(3)]
    fig = overlay_figure("lvl", runs)
    ax = fig.axes[0]
    legend = ax.get_legend()
    texts = [t.get_text() for t in legend.get_texts()]
    assert len(texts) == 2 and texts[0].startswith("a ") and texts[1].startswith("b ")
    for handle, name in zip(legend.legend_handles, "ab", strict=True):
        lines = [ln for ln in ax.get_lines() if ln.get_color() == handle.get_color()]
        assert len(lines) == 3 + 1  # each seed thin, plus the median
        assert to_rgba(handle.get_color()) != to_rgba(
            next(
                h for h, n in zip(legend.legend_handles, "ab", strict=True) if n != name
            ).get_color()
        )
    median = next(ln for ln in ax.get_lines() if ln.get_label().startswith("a "))
    assert np.allclose(median.get_ydata(), 100 * 0.02 * (1 - np.linspace(0, 1, 11)))


def test_comparison_table_gives_mean_and_worst_over_seeds() -> None:
    runs = [fake_run("a", s, v) for s, v in enumerate((0.01, 0.03, 0.05))]
    runs += [fake_run("b", s, v) for s, v in enumerate((1.0, 3.0, 1.0))]
    md = comparison_markdown(runs, "physics", "cmd")
    row_a = next(line for line in md.splitlines() if line.startswith("| a |"))
    cells = [c.strip() for c in row_a.strip("|").split("|")]
    assert cells[1] == "3 (5)"  # max err [cm]: mean 3 cm, worst 5 cm
    assert cells[2] == "1.5 (2.5)"  # rms err [cm]
    row_b = next(line for line in md.splitlines() if line.startswith("| b |"))
    settle = [c.strip() for c in row_b.strip("|").split("|")][5]
    assert settle == "never (never)"  # one seed that never settles makes the mean unknown
