"""Putting a frame on the window: the scene, the side panel, the camera inset, overlays.

:class:`WindowPainter` lays the window out (the arena scene on the left, the panel on
the right, ``PANEL_WIDTH_PX`` wide at a 1200 x 800 window and scaled with the text by
:func:`~sandbox.play.window.ui_scale`), draws what changed and puts only those areas on
the screen (``pygame.display.update`` with the changed rectangles; a full ``flip`` after
a new layout). The window's state comes in a :class:`WindowContent`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pygame

from sandbox.play.camera_view import CameraView
from sandbox.play.draw import SceneFrame, SceneRenderer
from sandbox.play.hud import Hud, HudState, hud_lines
from sandbox.play.view import BACKGROUND, FloatArray
from sandbox.play.window import ui_scale
from sandbox.world.level import Level

PANEL_WIDTH_PX = 300
"""Width of the side panel [px] at a 1200 x 800 window (less in a narrow one)."""

FONT_PX = 18
"""The panel's font size at a 1200 x 800 window [px]."""


@dataclass(frozen=True)
class WindowContent:
    """What one frame shows.

    Attributes:
        scene: what moves in the arena.
        hud: the panel's state (its ``width_chars`` is filled in here).
        overlay: a box over the scene: (title, lines), or None.
        banner: a large centred text over the scene (the countdown), or ''.
        camera_sensor: the sensor whose camera frame the inset shows (None: no inset).
    """

    scene: SceneFrame
    hud: HudState
    overlay: tuple[str, list[str]] | None = None
    banner: str = ""
    camera_sensor: object | None = None


class WindowPainter:
    """Draws :class:`WindowContent` on the window, only what changed.

    Args:
        level: the level shown.
        path: the reference path, (n, 2) [m].
    """

    def __init__(self, level: Level, path: FloatArray) -> None:
        self.scene = SceneRenderer(level, np.asarray(path, dtype=np.float64))
        self.camera = CameraView()
        self.scale = 1.0
        self.hud = Hud(FONT_PX)

    def _rescale(self, size: tuple[int, int]) -> None:
        scale = ui_scale(size)
        if scale != self.scale:
            self.scale = scale
            self.hud = Hud(round(FONT_PX * scale))

    def panel_width(self, width: int) -> int:
        """The panel's width in a window ``width`` pixels wide [px]."""
        return min(round(PANEL_WIDTH_PX * self.scale), max(160, width // 3))

    def draw(self, screen: pygame.Surface, content: WindowContent) -> None:
        """Draw what changed and put it on the screen."""
        width, height = screen.get_size()
        self._rescale((width, height))
        panel_w = self.panel_width(width)
        scene_rect = (0, 0, max(1, width - panel_w), height)
        full = self.scene.layout(scene_rect)
        if full:
            self.hud.invalidate()
        dirty = self.scene.draw(screen, content.scene)
        panel = pygame.Rect(width - panel_w, 0, panel_w, height)
        chars = max(12, (panel_w - 24) // max(1, self.hud.char_width))
        hud = dataclasses.replace(content.hud, width_chars=chars)
        changed = self.hud.draw_panel(screen, panel, hud_lines(hud))
        dirty += changed
        if content.camera_sensor is not None:
            bottom = self.hud.bottom
            inset = pygame.Rect(
                panel.left + 10, bottom + 8, panel_w - 20, max(10, height - bottom - 18)
            )
            drawn = self.camera.draw(screen, inset, content.camera_sensor, force=panel in changed)
            if drawn is not None:
                dirty.append(drawn)
        area = pygame.Rect(scene_rect)
        if content.overlay is not None:
            covered = self.hud.draw_overlay(screen, area, *content.overlay)
            self.scene.covered(covered)
            dirty.append(covered)
        if content.banner:
            covered = self.hud.draw_banner(screen, area, content.banner)
            self.scene.covered(covered)
            dirty.append(covered)
        if full:
            pygame.display.flip()
        else:
            pygame.display.update(dirty)


def show_notice(screen: pygame.Surface, title: str, lines: list[str]) -> None:
    """Fill the window and show a notice box at once (before the session starts)."""
    screen.fill(BACKGROUND)
    scale = ui_scale(screen.get_size())
    Hud(round(FONT_PX * scale)).draw_overlay(screen, screen.get_rect(), title, lines)
    pygame.display.flip()
    pygame.event.pump()  # let the window system show it
