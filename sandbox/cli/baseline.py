"""``skidsteer baseline save DIR``: record the error figures of a set of runs.

The test plugin's ``--skidsteer-baseline DIR`` compares each item's figures with the ones
recorded here (``sandbox.testing.baseline``). Runs are made exactly as the plugin makes
them (``sandbox.testing.runs``), so a baseline recorded with the same level, controller,
backend, seed and ``--set`` items as a pytest session matches it bit for bit.
"""

from __future__ import annotations

import argparse
from typing import Any


def add_baseline_command(sub: Any) -> argparse.ArgumentParser:
    """Add ``baseline`` (with its ``save`` action) to ``skidsteer``'s subparsers."""
    baseline: argparse.ArgumentParser = sub.add_parser(
        "baseline",
        help="record the error figures of runs, for the test plugin's regression check",
        description="Record regression baselines for the pytest plugin "
        "(pytest --skidsteer-baseline DIR).",
    )
    actions = baseline.add_subparsers(dest="action", required=True, metavar="ACTION")
    save = actions.add_parser(
        "save",
        help="run levels and record their figures in DIR/baseline.json",
        description="Run every level x seed with the controller and backend given and record "
        "their error figures in DIR/baseline.json (runs already recorded there are kept, the "
        "same run recorded again is replaced). Without LEVEL: every shipped level. Use the "
        "same options as the pytest session that will compare against it. Exit code 0 once "
        "recorded, whether or not the runs passed their criteria; 2 on bad input.",
    )
    save.add_argument("dir", metavar="DIR", help="the baseline folder (made if missing)")
    save.add_argument(
        "levels",
        nargs="*",
        metavar="LEVEL",
        help="level files, folders of them, or shipped level names",
    )
    save.add_argument("--controller", "-c", help="controller spec (default: each level's own)")
    save.add_argument("--backend", "-b", default="physics", help="physics (default) or kinematic")
    save.add_argument(
        "--seeds", type=int, metavar="N", help="seeds 0..N-1 (default: each level's own seed)"
    )
    save.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field of every level",
    )
    save.add_argument("--quiet", "-q", action="store_true", help="print only the total")
    save.set_defaults(func=cmd_baseline_save)
    return baseline


def cmd_baseline_save(args: argparse.Namespace) -> int:
    """``skidsteer baseline save``."""
    from pathlib import Path

    from controllers.plugins import resolve_controller
    from sandbox.testing.baseline import FIGURES, baseline_entry, run_key, save_baseline
    from sandbox.testing.runs import RunSpec, level_files, run_once, shown_path
    from sandbox.world.errors import SandboxError
    from sandbox.world.level import load_level
    from sandbox.world.shipped import shipped_levels

    if args.seeds is not None and args.seeds < 1:
        raise SandboxError(f"--seeds {args.seeds}: expected a count >= 1")
    if args.controller:
        resolve_controller(args.controller)  # fail before any run
    paths = level_files(args.levels) if args.levels else [p.resolve() for p in shipped_levels()]
    levels = [(load_level(shown_path(p), args.set), shown_path(p)) for p in paths]
    seeds: list[int | None] = [None] if args.seeds is None else list(range(args.seeds))
    entries: dict[str, dict[str, Any]] = {}
    for level, source in levels:
        for seed in seeds:
            spec = RunSpec(level, source, args.controller, args.backend, seed)
            result = run_once(spec)
            key = run_key(level.name, spec.label, spec.backend, int(result.summary["seed"]))
            entries[key] = baseline_entry(result.summary, spec.label, result.passed, args.set)
            if not args.quiet:
                figures = ", ".join(
                    f"{words} {entries[key]['figures'][name] * factor:.3g} {unit}"
                    for name, (words, unit, factor) in FIGURES.items()
                    if entries[key]["figures"][name] is not None
                )
                verdict = "passed" if result.passed else "FAILED"
                print(f"{key}: {verdict}; {figures}")
    path = save_baseline(Path(args.dir), entries)
    print(f"{len(entries)} runs recorded -> {path}")
    return 0
