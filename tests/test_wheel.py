"""The wheel carries the shipped levels: built, installed apart from the source tree, run.

The wheel is built without build isolation (offline: the test environment's setuptools)
and installed with no dependencies into a fresh virtual environment, which sees this
environment's third-party packages through a ``.pth`` line but not the source tree.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_wheel_ships_levels_and_runs_one_by_name(tmp_path: Path) -> None:
    wheels = tmp_path / "wheels"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(ROOT),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(wheels),
        ],
        check=True,
        capture_output=True,
        cwd=tmp_path,
    )
    (wheel,) = wheels.glob("skidsteer-*.whl")
    env_dir = tmp_path / "fresh"
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    # third-party packages from here (a plain path line: the editable install's own .pth
    # hook, which points at the source tree, is not run from there)
    Path(purelib, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "--no-deps",
            "--no-index",
            "-q",
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(SDL_VIDEODRIVER="dummy", MPLBACKEND="Agg")
    where = subprocess.run(
        [str(python), "-c", "import sandbox; print(sandbox.__file__)"],
        cwd=elsewhere,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    assert Path(where.stdout.strip()).is_relative_to(env_dir)  # not the source tree
    skidsteer = env_dir / "bin" / "skidsteer"
    listed = subprocess.run(
        [str(skidsteer), "list"], cwd=elsewhere, env=env, check=True, capture_output=True, text=True
    ).stdout
    for level in (ROOT / "levels").glob("*.toml"):
        assert f"  {level.stem} " in listed
    ran = subprocess.run(
        [
            str(skidsteer),
            "run",
            "paper-line",
            "-b",
            "kinematic",
            "-q",
            "--duration",
            "2",
            "--no-plots",
            "-o",
            "out",
        ],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
    )
    assert ran.returncode in (0, 1), ran.stderr  # it ran (2 s cannot settle: criteria fail)
    summary = json.loads((elsewhere / "out" / "summary.json").read_text())
    assert summary["level"] == "paper-line" and summary["control_steps"] == 100
