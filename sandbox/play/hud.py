"""The heads-up display: the side panel's text, the help overlay, the results overlay.

:func:`hud_lines` turns a :class:`HudState` into lines of text (no pygame, testable);
:class:`Hud` renders them. Text is costly to render, so only the panel lines whose text
changed are redrawn, at most every ``refresh_every`` frames (15 Hz at 60 fps); overlays
are rendered once per content.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import pygame

from sandbox.play.view import Colour

TEXT: Colour = (225, 227, 232)
DIM: Colour = (150, 154, 162)
GOOD: Colour = (110, 210, 120)
WARN: Colour = (245, 190, 70)
BAD: Colour = (240, 100, 90)
PANEL: Colour = (38, 41, 47)

Line = tuple[str, Colour]

HELP: tuple[str, ...] = (
    "arrows / WASD   drive the tracks (override while held)",
    "Shift           full speed forward/back",
    "Space           autopilot off / on",
    "P               pause          N  single step (paused)",
    "R               reset the level (same controller)",
    "+ / -           simulation speed",
    "Tab             next controller (and -c plug-in)",
    "V               camera view on / off",
    "H               this help",
    "Esc             quit (a --manual game: results first)",
    "Enter           save a high score's name (Esc skips)",
)


@dataclass(frozen=True, slots=True)
class HudState:
    """What the panel shows for one frame.

    Attributes:
        level: level name.
        t_s: simulation time [s].
        duration_s: run length [s].
        position_error_m: distance from the robot to the reference point [m].
        heading_error_rad: heading error, wrapped [rad].
        controller: the active controller.
        mode: ``AUTOPILOT``, ``MANUAL`` or ``REPLAY``.
        override: the keyboard is overriding the autopilot.
        driver: who drove the last step (``controller``/``keyboard``/None).
        wheel_cmd_radps: last commanded wheel speeds (left, right) [rad/s].
        wheel_radps: measured wheel speeds (left, right) [rad/s].
        surge_mps: surge u [m/s].
        yaw_rate_radps: yaw rate r [rad/s].
        sim_speed: simulation speed relative to real time [-].
        paused: whether the simulation is paused.
        fps: frames per second [1/s].
        frame_ms: time spent on a frame, waiting excluded [ms].
        backend: backend name.
        seed: the run's seed.
        keyboard_steps: steps the keyboard drove.
        camera: ``on``, ``off`` or ``none`` (no camera on this level).
        message: a warning to show (a controller error), or ''.
        width_chars: characters a panel line holds (longer names are shortened).
        countdown: the countdown's digit before the reference starts (0: none).
        ghost: who the ghost robot is ('' for no ghost).
    """

    level: str
    t_s: float
    duration_s: float
    position_error_m: float
    heading_error_rad: float
    controller: str
    mode: str
    override: bool
    driver: str | None
    wheel_cmd_radps: tuple[float, float]
    wheel_radps: tuple[float, float]
    surge_mps: float
    yaw_rate_radps: float
    sim_speed: float
    paused: bool
    fps: float
    frame_ms: float
    backend: str
    seed: int
    keyboard_steps: int
    camera: str = "none"
    message: str = ""
    width_chars: int = 34
    countdown: int = 0
    ghost: str = ""


def format_speed(speed: float) -> str:
    """A simulation speed as ``x2``, ``x1/4``.

    >>> format_speed(2.0), format_speed(0.25), format_speed(1.0)
    ('x2', 'x1/4', 'x1')
    """
    if speed >= 1.0:
        return f"x{speed:g}"
    return f"x1/{1.0 / speed:g}"


def shorten_middle(text: str, width: int) -> str:
    """``text`` cut to ``width`` characters by an ellipsis in the middle, if longer.

    >>> shorten_middle("examples/my_controller.py:MyController", 24)
    'examples/my…MyController'
    >>> shorten_middle("smc1", 24)
    'smc1'
    """
    if len(text) <= width:
        return text
    if width <= 1:
        return text[:width]
    keep = width - 1
    head = keep // 2
    return text[:head] + "…" + text[len(text) - (keep - head) :]


def hud_lines(state: HudState) -> list[Line]:
    """The panel's lines of text and their colours."""
    width = max(state.width_chars, 12)
    mode_colour = GOOD if state.mode == "AUTOPILOT" else WARN
    mode = state.mode
    if state.override:
        mode = f"{mode} - KEYBOARD OVERRIDE"
        mode_colour = WARN
    lines: list[Line] = [
        (shorten_middle(state.level, width), TEXT),
        (f"t {state.t_s:7.2f} / {state.duration_s:g} s", TEXT),
        ("", TEXT),
        (mode, mode_colour),
        (f"controller  {shorten_middle(state.controller, width - 12)}", TEXT),
        (f"driver      {state.driver or '-'}", DIM),
        ("", TEXT),
        (f"position error {100.0 * state.position_error_m:7.2f} cm", TEXT),
        (f"heading error  {math.degrees(state.heading_error_rad):+7.1f} deg", TEXT),
        ("", TEXT),
        ("wheels [rad/s]    left   right", DIM),
        (f"  command      {state.wheel_cmd_radps[0]:+6.2f} {state.wheel_cmd_radps[1]:+7.2f}", TEXT),
        (f"  measured     {state.wheel_radps[0]:+6.2f} {state.wheel_radps[1]:+7.2f}", TEXT),
        (f"u {state.surge_mps:+.3f} m/s   r {state.yaw_rate_radps:+.2f} rad/s", TEXT),
        ("", TEXT),
        (
            f"sim speed {format_speed(state.sim_speed)}" + ("   PAUSED" if state.paused else ""),
            WARN if state.paused else TEXT,
        ),
        (f"{state.fps:5.1f} fps   frame {state.frame_ms:5.2f} ms", DIM),
        (f"{state.backend} backend   seed {state.seed}", DIM),
        (f"keyboard steps {state.keyboard_steps}", DIM),
        (f"camera {state.camera}", DIM),
        ("H help   Esc quit", DIM),
    ]
    if state.ghost:
        lines.insert(6, (f"ghost       {shorten_middle(state.ghost, width - 12)}", DIM))
    if state.message:
        lines.append(("", TEXT))
        lines.extend((chunk, BAD) for chunk in _wrap(state.message, width))
    return lines


def _wrap(text: str, width: int) -> list[str]:
    words, lines, line = text.split(), [], ""
    for word in words:
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}".strip()
    if line:
        lines.append(line)
    return lines


class Hud:
    """Renders the panel and the overlays with a monospaced system font.

    The panel is drawn straight onto the window and only its changed lines are redrawn,
    at most every ``refresh_every`` frames; its background is filled once per layout.

    Args:
        size_px: font size [px].
        refresh_every: redraw changed panel lines at most every this many frames.
    """

    def __init__(self, size_px: int = 18, refresh_every: int = 4) -> None:
        self.font = pygame.font.Font(None, size_px + 8)  # overlay titles
        self.mono = pygame.font.SysFont("dejavusansmono,couriernew,monospace", size_px - 4)
        self.line_height = self.mono.get_linesize() + 2
        self.char_width = max(1, self.mono.size("M")[0])
        self.big = pygame.font.Font(None, 8 * size_px)  # the countdown
        self.refresh_every = refresh_every
        self._rows: list[Line | None] = []
        self._rect: pygame.Rect | None = None
        self._age = 0
        self._count = 0
        self.bottom = 0
        self._overlays: dict[tuple[str, tuple[str, ...], int], pygame.Surface] = {}
        self._banners: dict[str, pygame.Surface] = {}

    def invalidate(self) -> None:
        """Make the next panel draw a full one."""
        self._rect = None

    def draw_panel(
        self, surface: pygame.Surface, rect: pygame.Rect, lines: list[Line]
    ) -> list[pygame.Rect]:
        """Draw the panel's changed lines into ``rect``; returns the areas that changed.

        ``self.bottom`` is then the pixel row below the text.
        """
        changed: list[pygame.Rect] = []
        self._age += 1
        if self._rect != rect or len(lines) != self._count:
            surface.fill(PANEL, rect)
            changed.append(rect.copy())
            self._rect = rect.copy()
            self._rows = []
            self._count = len(lines)
        elif self._age < self.refresh_every:
            return changed
        self._age = 0
        rows = max(len(lines), len(self._rows))
        self._rows += [None] * (rows - len(self._rows))
        top = rect.top + 10
        for i in range(rows):
            line = lines[i] if i < len(lines) else ("", PANEL)
            if self._rows[i] == line:
                continue
            row = pygame.Rect(rect.left, top + i * self.line_height, rect.width, self.line_height)
            surface.fill(PANEL, row)
            if line[0]:
                surface.blit(
                    self.mono.render(line[0], True, line[1], PANEL), (row.left + 12, row.top)
                )
            self._rows[i] = line
            changed.append(row)
        self.bottom = top + len(lines) * self.line_height
        return changed

    def draw_overlay(
        self, surface: pygame.Surface, area: pygame.Rect, title: str, lines: Sequence[str]
    ) -> pygame.Rect:
        """A translucent box with a title and monospaced lines, centred in ``area``.

        Returns:
            The area it covers.
        """
        key = (title, tuple(lines), area.width)
        box = self._overlays.get(key)
        if box is None:
            rendered = [self.font.render(title, True, TEXT)]
            rendered += [self.mono.render(line, True, TEXT) for line in lines]
            width = min(max(r.get_width() for r in rendered) + 32, max(area.width - 20, 50))
            height = sum(r.get_height() + 4 for r in rendered) + 28
            box = pygame.Surface((width, height), pygame.SRCALPHA)
            box.fill((20, 22, 26, 225))
            y = 14
            for r in rendered:
                box.blit(r, (16, y))
                y += r.get_height() + 4
            if len(self._overlays) > 16:
                self._overlays.clear()
            self._overlays[key] = box
        return surface.blit(box, box.get_rect(center=area.center))

    def draw_banner(self, surface: pygame.Surface, area: pygame.Rect, text: str) -> pygame.Rect:
        """Large text (the countdown) on a translucent box, centred in ``area``.

        Returns:
            The area it covers.
        """
        box = self._banners.get(text)
        if box is None:
            rendered = self.big.render(text, True, WARN)
            box = pygame.Surface(
                (rendered.get_width() + 48, rendered.get_height() + 24), pygame.SRCALPHA
            )
            box.fill((20, 22, 26, 200))
            box.blit(rendered, (24, 12))
            self._banners[text] = box
        return surface.blit(box, box.get_rect(center=area.center))
