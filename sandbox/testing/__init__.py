"""Level runs as tests: a pytest plugin, a fixture, and regression baselines.

- :mod:`sandbox.testing.plugin`: the pytest plugin (entry point ``pytest11``), off unless
  ``--skidsteer-levels`` is given; it also offers the ``skidsteer_run`` fixture;
- :mod:`sandbox.testing.settings`: the plugin's checked options (light: no simulation);
- :mod:`sandbox.testing.items`: the collector of a level file and its test items;
- :mod:`sandbox.testing.runs`: one run, as the plugin and ``skidsteer baseline save`` do it;
- :mod:`sandbox.testing.baseline`: the figures a baseline records and how a run compares;
- :mod:`sandbox.testing.messages`: the failure message of a run.

Only :mod:`~sandbox.testing.plugin`, :mod:`~sandbox.testing.settings` and
:mod:`~sandbox.testing.items` import pytest, which is a test dependency; the others serve
the command line too.
"""
