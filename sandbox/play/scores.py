"""High scores: the best games per level, kept in the user's data folder with their recordings.

A level's table is keyed by the level's name, the backend and a digest of the level's
validated content, so a level changed by ``--set`` overrides (or edited) has its own
table. Only a game the player drove alone (no autopilot step) that ran the level's whole
duration enters; its score is the game's ranking figure (the maximum position error
after the settle time, or the overall maximum when the run never settles) [m], smaller
is better. Each entry keeps the game's recording, so the best run can be raced as a ghost
(:mod:`sandbox.play.ghost`).

Files (``skidsteer-highscores`` JSON, strict like every project file)::

    DATA/highscores.json          the tables
    DATA/ghosts/KEY-N.json        the recording of each entry

``DATA`` is ``platformdirs.user_data_path("skidsteer")`` (``~/.local/share/skidsteer`` on
Linux), or the folder ``SKIDSTEER_DATA_DIR`` names. No pygame here.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from sandbox.play.game import FALLBACK_KEY, RANK_KEY
from sandbox.play.record import Recording
from sandbox.world.errors import SandboxError
from sandbox.world.level import Level

TABLE_SIZE = 10
"""Entries kept per level."""

NAME_LENGTH = 16
"""Longest player name [characters]."""


class ScoresError(SandboxError):
    """The high-score file is unreadable or invalid."""


def data_dir() -> Path:
    """The folder high scores and their recordings live in."""
    override = os.environ.get("SKIDSTEER_DATA_DIR")
    if override:
        return Path(override)
    import platformdirs

    return Path(platformdirs.user_data_path("skidsteer", appauthor=False))


def level_key(level: Level, backend: str) -> str:
    """The table a game on ``level`` with ``backend`` belongs to: ``NAME-BACKEND-DIGEST``."""
    content = json.dumps(level.model_dump(mode="json"), sort_keys=True).encode()
    return f"{level.name}-{backend}-{hashlib.sha256(content).hexdigest()[:10]}"


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Score(_Model):
    """One entry of a level's table."""

    name: str = Field(description="The player's name.")
    score_m: float = Field(ge=0, description="The ranking figure [m] (smaller is better).")
    ranked_by: str = Field(description="The summary key of the figure.")
    rms_m: float | None = Field(None, description="RMS position error [m].")
    seed: int = Field(description="The game's seed.")
    date: str = Field(description="When it was played (ISO 8601, UTC).")
    recording: str | None = Field(None, description="Its recording, relative to the folder.")


class Table(_Model):
    """A level's entries, best first."""

    level: str = Field(description="The level's name.")
    entries: list[Score] = Field(default_factory=list)


class ScoresFile(_Model):
    """``highscores.json``."""

    format: Literal["skidsteer-highscores"] = "skidsteer-highscores"
    version: Literal[1] = 1
    tables: dict[str, Table] = Field(default_factory=dict)


def game_score(summary: Mapping[str, Any], autopilot_share: float) -> tuple[float, str] | None:
    """A game's score [m] and its key, or None when it cannot enter a table.

    It cannot when the autopilot drove any step, the run stopped before the level's
    duration, or the figure is missing.
    """
    if autopilot_share > 0.0 or summary.get("error"):
        return None
    for key in (RANK_KEY, FALLBACK_KEY):
        value = summary.get(key)
        if value is not None:
            return float(value), key
    return None


class HighScores:
    """The high-score tables in a folder (default: :func:`data_dir`).

    Raises:
        ScoresError: ``highscores.json`` exists but is not a valid high-score file.
    """

    def __init__(self, folder: Path | None = None) -> None:
        self.folder = folder if folder is not None else data_dir()
        self.path = self.folder / "highscores.json"
        self.data = self._load()

    def _load(self) -> ScoresFile:
        try:
            raw = json.loads(self.path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return ScoresFile()
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ScoresError(f"{self.path}: not a readable high-score file: {exc}") from None
        try:
            return ScoresFile.model_validate(raw)
        except ValidationError as exc:
            first = exc.errors(include_url=False)[0]
            loc = ".".join(str(p) for p in first["loc"])
            raise ScoresError(f"{self.path}: {loc}: {first['msg']}") from None

    def table(self, key: str) -> list[Score]:
        """A level's entries, best first (empty when none)."""
        table = self.data.tables.get(key)
        return [] if table is None else list(table.entries)

    def place(self, key: str, score_m: float) -> int | None:
        """The 1-based place ``score_m`` would take, or None when it would not enter."""
        entries = self.table(key)
        place = 1 + sum(1 for e in entries if e.score_m <= score_m)
        return place if place <= TABLE_SIZE else None

    def add(
        self,
        key: str,
        level_name: str,
        name: str,
        score_m: float,
        ranked_by: str,
        recording: Recording,
        rms_m: float | None = None,
    ) -> int | None:
        """Enter a game, save its recording and the file; return its place (None: not in).

        Args:
            key: the table (:func:`level_key`).
            level_name: the level's name, for people reading the file.
            name: the player's name (shortened to ``NAME_LENGTH``).
            score_m: the score [m].
            ranked_by: the summary key of the score.
            recording: the game's recording (saved beside the table).
            rms_m: RMS position error [m], for the table.
        """
        place = self.place(key, score_m)
        if place is None:
            return None
        entries = self.table(key)
        number = 1 + max(
            (int(e.recording.rsplit("-", 1)[1].split(".")[0]) for e in entries if e.recording),
            default=0,
        )
        relative = f"ghosts/{key}-{number}.json"
        recording.save(self.folder / relative)
        now = datetime.datetime.now(datetime.UTC).replace(microsecond=0).isoformat()
        entry = Score(
            name=(name.strip() or "player")[:NAME_LENGTH],
            score_m=score_m,
            ranked_by=ranked_by,
            rms_m=rms_m,
            seed=recording.seed,
            date=now,
            recording=relative,
        )
        entries.insert(place - 1, entry)
        for dropped in entries[TABLE_SIZE:]:
            if dropped.recording:
                (self.folder / dropped.recording).unlink(missing_ok=True)
        tables = dict(self.data.tables)
        tables[key] = Table(level=level_name, entries=entries[:TABLE_SIZE])
        self.data = ScoresFile(tables=tables)
        self.save()
        return place

    def save(self) -> None:
        """Write ``highscores.json``."""
        self.folder.mkdir(parents=True, exist_ok=True)
        text = json.dumps(self.data.model_dump(mode="json"), indent=1)
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(text + "\n", encoding="utf-8")
        tmp.replace(self.path)

    def best_recording(self, key: str) -> tuple[Score, Path] | None:
        """The best entry that has a recording on disk, and that recording's path."""
        for entry in self.table(key):
            if entry.recording and (self.folder / entry.recording).is_file():
                return entry, self.folder / entry.recording
        return None

    def lines(self, key: str, highlight: int | None = None) -> list[str]:
        """The table as text lines (``highlight``: the 1-based place to mark)."""
        entries = self.table(key)
        if not entries:
            return ["no high scores yet on this level"]
        lines = ["high scores"]
        for i, e in enumerate(entries, start=1):
            mark = ">" if i == highlight else " "
            lines.append(
                f"{mark}{i:>2}. {e.name:<{NAME_LENGTH}} {100.0 * e.score_m:7.2f} cm  {e.date[:10]}"
            )
        return lines


class NameEntry:
    r"""The name typed at the end of a game that made the table (no pygame: text only).

    The default name is kept if Enter is pressed at once, and replaced by the first
    character typed.

    >>> entry = NameEntry("player")
    >>> for ch in "ann\x08e!":
    ...     entry.key(ch)
    >>> entry.text
    'ane!'
    """

    def __init__(self, default: str = "") -> None:
        self.text = default[:NAME_LENGTH]
        self._untouched = True

    def key(self, char: str) -> None:
        """Apply a typed character: a printable one is added, backspace removes one."""
        if self._untouched and char:
            self.text = ""
            self._untouched = False
        if char == "\x08":
            self.text = self.text[:-1]
        elif char.isprintable() and char and len(self.text) < NAME_LENGTH:
            self.text += char


def default_player_name() -> str:
    """The login name, as the name a high score is entered with unless one is typed."""
    for var in ("SKIDSTEER_PLAYER", "USER", "USERNAME"):
        name = os.environ.get(var, "").strip()
        if name:
            return name[:NAME_LENGTH]
    return "player"
