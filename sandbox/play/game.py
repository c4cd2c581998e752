"""The game: a manual run's figures against the registered controllers' on the same level.

Each registered controller runs headless (``run_level``) on the player's level, backend
and seed, for as long as the player drove, with the level's parameters for it. The best
is the one with the smallest maximum position error after the settle time
(``max_position_error_after_settle_m``; the overall maximum when the run was too short
to settle). No pygame here.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from controllers import CONTROLLERS
from sandbox.sim.runner import run_level
from sandbox.world.level import Level

RANK_KEY = "max_position_error_after_settle_m"
"""The summary figure the controllers are ranked by [m]."""

FALLBACK_KEY = "max_position_error_m"
"""Ranked by this when nobody has ``RANK_KEY`` (a run shorter than the settle time) [m]."""


@dataclass(frozen=True, slots=True)
class Figures:
    """One run's headline figures.

    Attributes:
        name: the controller, or ``you`` for the player.
        max_after_settle_m: largest position error after the settle time [m].
        rms_m: RMS position error over the run [m].
        max_m: largest position error [m].
        final_m: position error at the end [m].
        settle_time_s: when the error entered the settle band for good [s].
        passed: whether the level's criteria held.
        error: why the run stopped early, if it did.
        player: the player's figures (ranked even when the session ended early).
    """

    name: str
    max_after_settle_m: float | None
    rms_m: float | None
    max_m: float | None
    final_m: float | None
    settle_time_s: float | None
    passed: bool
    error: str | None = None
    player: bool = False

    @classmethod
    def from_summary(
        cls, name: str, summary: Mapping[str, Any], *, player: bool = False
    ) -> Figures:
        """The figures of a ``summary.json`` mapping."""
        return cls(
            name=name,
            max_after_settle_m=summary.get(RANK_KEY),
            rms_m=summary.get("rms_position_error_m"),
            max_m=summary.get(FALLBACK_KEY),
            final_m=summary.get("final_position_error_m"),
            settle_time_s=summary.get("settle_time_s"),
            passed=bool(summary.get("passed")),
            error=summary.get("error"),
            player=player,
        )

    def rank_value(self, use_fallback: bool) -> float:
        """The value ranked by [m] (inf when missing or the run failed to complete)."""
        value = self.max_m if use_fallback else self.max_after_settle_m
        if self.error is not None and not self.player:
            return math.inf
        return math.inf if value is None else value


@dataclass(frozen=True, slots=True)
class GameResult:
    """The player's figures, every controller's, and the best controller.

    A run in which the autopilot drove some steps is not the player's alone: it is
    ranked apart (``ranked`` False), never wins, and shows the autopilot's share.

    Attributes:
        player: the player's figures.
        controllers: every controller's.
        ranked_by: the summary key ranked by.
        autopilot_share: the fraction of the player's steps the autopilot drove [-].
    """

    player: Figures
    controllers: tuple[Figures, ...]
    ranked_by: str
    autopilot_share: float = 0.0

    @property
    def ranked(self) -> bool:
        """Whether the player drove every step (only then is the run ranked as theirs)."""
        return self.autopilot_share == 0.0

    @property
    def best(self) -> Figures | None:
        """The best controller (None when none completed)."""
        fallback = self.ranked_by == FALLBACK_KEY
        done = [f for f in self.controllers if math.isfinite(f.rank_value(fallback))]
        return min(done, key=lambda f: f.rank_value(fallback)) if done else None

    @property
    def player_won(self) -> bool:
        """Whether the player, driving alone, did at least as well as the best controller."""
        if not self.ranked:
            return False
        best = self.best
        fallback = self.ranked_by == FALLBACK_KEY
        return best is None or self.player.rank_value(fallback) <= best.rank_value(fallback)

    def to_json(self) -> dict[str, Any]:
        """For ``game.json``."""
        best = self.best
        return {
            "ranked_by": self.ranked_by,
            "player": asdict(self.player),
            "controllers": [asdict(f) for f in self.controllers],
            "best": None if best is None else best.name,
            "player_won": self.player_won,
            "ranked": self.ranked,
            "autopilot_share": self.autopilot_share,
        }

    def table(self) -> list[str]:
        """A small text table: the player, then the controllers best first."""
        fallback = self.ranked_by == FALLBACK_KEY
        rows = sorted(self.controllers, key=lambda f: f.rank_value(fallback))
        best = self.best
        label = "max err" if fallback else "max after settle"
        lines = [
            f"{'':<16}{label:>17}{'rms':>10}{'final':>10}{'settle':>9}  passed",
        ]
        for figures in (self.player, *rows):
            mark = " *" if best is not None and figures is best else "  "
            if figures is self.player and not self.ranked:
                mark = " -"
            key = figures.max_m if fallback else figures.max_after_settle_m
            settle = figures.settle_time_s
            lines.append(
                f"{figures.name + mark:<16}{_cm(key):>17}{_cm(figures.rms_m):>10}"
                f"{_cm(figures.final_m):>10}"
                f"{'never' if settle is None else f'{settle:.1f} s':>9}  "
                + (
                    "error"
                    if figures.error and not figures.player
                    else "yes"
                    if figures.passed
                    else "no"
                )
            )
        if not self.ranked:
            lines.append(
                f"- not ranked as yours: the autopilot drove "
                f"{100.0 * self.autopilot_share:.0f}% of the steps"
            )
        elif best is None:
            lines.append("no controller completed the level")
        elif self.player_won:
            lines.append(f"you beat the best controller ({best.name})")
        else:
            ratio = self.player.rank_value(fallback) / max(best.rank_value(fallback), 1e-12)
            lines.append(f"best controller: {best.name} ({ratio:.1f}x smaller error than yours)")
        return lines


def compare_with_controllers(
    level: Level,
    player_summary: Mapping[str, Any],
    *,
    backend: str,
    seed: int,
    duration_s: float,
    names: Iterable[str] | None = None,
    autopilot_share: float = 0.0,
) -> GameResult:
    """Run the controllers headless on the player's level and rank them with the player.

    Args:
        level: the level played.
        player_summary: the player's ``summary.json`` mapping.
        backend: the backend played on.
        seed: the seed played with.
        duration_s: how long the player drove [s]; the controllers run as long.
        names: the controllers to run (default: every registered one).
        autopilot_share: the fraction of the player's steps the autopilot drove [-].
    """
    figures = []
    for name in list(names) if names is not None else list(CONTROLLERS):
        result = run_level(
            level,
            controller=name,
            backend=backend,
            seed=seed,
            duration_s=duration_s,
            plots=False,
        )
        figures.append(Figures.from_summary(name, result.summary))
    name = "you" if autopilot_share == 0.0 else "you+autopilot"
    player = Figures.from_summary(name, player_summary, player=True)
    use_fallback = all(f.max_after_settle_m is None for f in (player, *figures))
    return GameResult(
        player, tuple(figures), FALLBACK_KEY if use_fallback else RANK_KEY, autopilot_share
    )


def _cm(value: float | None) -> str:
    return "n/a" if value is None else f"{100.0 * value:.2f} cm"


@dataclass(frozen=True)
class PlayResult:
    """How a session ended: its summary, the ranking of a game, the level's high scores."""

    summary: dict[str, Any]
    game: GameResult | None = None
    scores: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        """The results, as text lines (for the window and the terminal)."""
        s = self.summary

        def cm(key: str) -> str:
            value = s.get(key)
            return "n/a" if value is None else f"{100.0 * value:.2f} cm"

        lines = [
            f"{s['controller']} on {s['level']}: simulated {s['simulated_s']:.2f} s",
            f"max error after settle {cm('max_position_error_after_settle_m')}   "
            f"rms {cm('rms_position_error_m')}   final {cm('final_position_error_m')}",
            "PASSED" if s["passed"] else "FAILED" + (f" ({s['error']})" if s["error"] else ""),
        ]
        if self.game is not None:
            lines += ["", *self.game.table()]
        if self.scores:
            lines += ["", *self.scores]
        return lines
