"""Opening the play window: sized from the display, sharp on high-DPI screens, or a clear no.

- Size: ``PREFERRED_SIZE``, cut to what the desktop leaves free after the title bar and
  a task bar (``DESKTOP_MARGIN_PX``); on large (high-DPI) desktops it grows with them,
  and the text grows with the window (:func:`ui_scale`). The arena is fitted into what
  the side panel leaves, so the whole arena and panel are visible from 1280 x 720 up.
- High DPI: SDL is asked to make the process DPI-aware (the ``SDL_WINDOWS_DPI_AWARENESS``
  hint), so the window is drawn at the screen's own resolution instead of being
  stretched by the system, and its pixels are the screen's.
- No display: when SDL has no real video driver (``DISPLAY`` unset, say) it falls back to
  its offscreen driver and a window would run invisibly. :func:`open_window` refuses
  that with :class:`NoDisplayError`, unless asked for headless (the ``dummy`` driver,
  for scripts and tests).
"""

from __future__ import annotations

import os
import sys

import pygame

from sandbox.world.errors import SandboxError

PREFERRED_SIZE = (1200, 800)
"""The window's size on an ordinary screen [px]."""

MIN_SIZE = (800, 540)
"""The smallest window opened [px] (smaller desktops get the desktop's size)."""

DESKTOP_MARGIN_PX = (40, 110)
"""Kept free of the desktop's width and height (title bar, task bar, dock) [px]."""

INVISIBLE_DRIVERS = ("offscreen", "dummy")
"""SDL video drivers that show nothing."""


class NoDisplayError(SandboxError):
    """There is no display to open the play window on."""


def window_size(desktop: tuple[int, int]) -> tuple[int, int]:
    """The window size [px] for a desktop of ``desktop`` pixels.

    ``PREFERRED_SIZE`` scaled with the desktop beyond 1920 x 1080 (a high-DPI screen),
    and cut to what the desktop leaves free.

    >>> window_size((1280, 720)), window_size((1366, 768)), window_size((1920, 1080))
    ((1200, 610), (1200, 658), (1200, 800))
    >>> window_size((3840, 2160))
    (2400, 1600)
    """
    free_w = max(desktop[0] - DESKTOP_MARGIN_PX[0], 1)
    free_h = max(desktop[1] - DESKTOP_MARGIN_PX[1], 1)
    scale = max(1.0, min(desktop[0] / 1920, desktop[1] / 1080))
    width = min(round(PREFERRED_SIZE[0] * scale), free_w)
    height = min(round(PREFERRED_SIZE[1] * scale), free_h)
    return (max(width, min(MIN_SIZE[0], free_w)), max(height, min(MIN_SIZE[1], free_h)))


def ui_scale(size: tuple[int, int]) -> float:
    """How much larger than on a 1200 x 800 window text and the panel are drawn [-].

    >>> ui_scale((1200, 800)), ui_scale((1200, 610)), ui_scale((2400, 1600))
    (1.0, 1.0, 2.0)
    """
    factor = min(size[0] / PREFERRED_SIZE[0], size[1] / PREFERRED_SIZE[1])
    return round(max(1.0, min(factor, 3.0)) * 4) / 4


def init_display(headless: bool) -> str:
    """Initialise SDL's video; the driver's name.

    Args:
        headless: use SDL's ``dummy`` driver (no window shown; scripts and tests).

    Raises:
        NoDisplayError: no real video driver, and not headless.
    """
    hint = (
        "pass --headless to run without one, or replay a recording with "
        "`skidsteer replay --headless FILE`"
    )
    if headless:
        os.environ["SDL_VIDEODRIVER"] = "dummy"
    elif (
        sys.platform.startswith("linux")
        and not os.environ.get("SDL_VIDEODRIVER")
        and not os.environ.get("DISPLAY")
        and not os.environ.get("WAYLAND_DISPLAY")
    ):
        raise NoDisplayError(
            f"no display to open the play window on (neither DISPLAY nor "
            f"WAYLAND_DISPLAY is set): {hint}"
        )
    os.environ.setdefault("SDL_WINDOWS_DPI_AWARENESS", "permonitorv2")
    try:
        pygame.display.init()
    except pygame.error as exc:
        raise NoDisplayError(f"cannot open the play window: {exc}; {hint}") from None
    driver = str(pygame.display.get_driver())
    asked = os.environ.get("SDL_VIDEODRIVER", "").lower()
    if driver in INVISIBLE_DRIVERS and asked not in INVISIBLE_DRIVERS:
        pygame.display.quit()
        raise NoDisplayError(
            f"no display to open the play window on (SDL fell back to its "
            f"{driver!r} driver; is DISPLAY set?): {hint}"
        )
    return driver


def open_window(
    title: str, size: tuple[int, int] | None = None, *, headless: bool = False
) -> pygame.Surface:
    """Initialise the display and fonts and open a resizable window.

    Args:
        title: the window's title.
        size: its size [px] (None: :func:`window_size` of the desktop).
        headless: no visible window (SDL's ``dummy`` driver).

    Raises:
        NoDisplayError: there is no display (and not headless).
    """
    init_display(headless)
    pygame.font.init()
    if size is None:
        desktops = pygame.display.get_desktop_sizes()
        size = window_size(desktops[0]) if desktops else PREFERRED_SIZE
    try:
        screen = pygame.display.set_mode(size, pygame.RESIZABLE)
    except pygame.error as exc:
        raise NoDisplayError(f"cannot open the play window: {exc}") from None
    pygame.display.set_caption(title)
    return screen
