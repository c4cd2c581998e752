"""Interactive play: a pygame window around the simulation, recording, replay.

- :mod:`sandbox.play.session`: the session (simulation, active controller, inputs), and
  headless replay. No pygame.
- :mod:`sandbox.play.record`: the recording file (JSON). No pygame.
- :mod:`sandbox.play.keyboard`: drive keys to wheel speeds. No pygame.
- :mod:`sandbox.play.game`: a manual run ranked against the controllers. No pygame.
- :mod:`sandbox.play.app`: the window's loop (events, fixed-step accumulator).
- :mod:`sandbox.play.draw`: all scene drawing; :mod:`sandbox.play.hud`: the text.
- the ``play`` and ``replay`` subcommands are :mod:`sandbox.cli.play`.

Only ``app``, ``draw`` and ``hud`` import pygame; importing this package does not.
"""
