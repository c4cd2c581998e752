"""The window's keys: pygame key codes for driving and for the commands (see ``HELP``)."""

from __future__ import annotations

from collections.abc import Set

import pygame

from sandbox.play.keyboard import DriveKeys

FORWARD = frozenset({pygame.K_UP, pygame.K_w})
BACK = frozenset({pygame.K_DOWN, pygame.K_s})
LEFT = frozenset({pygame.K_LEFT, pygame.K_a})
RIGHT = frozenset({pygame.K_RIGHT, pygame.K_d})
BOOST = frozenset({pygame.K_LSHIFT, pygame.K_RSHIFT})
DRIVE_KEYS = FORWARD | BACK | LEFT | RIGHT | BOOST
"""Key codes that drive (arrows, WASD, Shift)."""

FASTER = frozenset({pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS})
SLOWER = frozenset({pygame.K_MINUS, pygame.K_KP_MINUS, pygame.K_UNDERSCORE})
ENTER = frozenset({pygame.K_RETURN, pygame.K_KP_ENTER})


def drive_keys(held: Set[int]) -> DriveKeys:
    """The drive keys among the held key codes."""
    return DriveKeys(
        forward=bool(held & FORWARD),
        back=bool(held & BACK),
        left=bool(held & LEFT),
        right=bool(held & RIGHT),
        boost=bool(held & BOOST),
    )
