"""Output paths: names that become file or folder names, and checks on ``--out``.

A level's ``name`` (or a controller label) becomes part of a default output folder such
as ``runs/NAME-CONTROLLER-BACKEND`` and of file names such as ``NAME-errors.png``. It is
reduced to letters, digits, ``_``, ``.`` and ``-`` (no separators, no leading dot), so no
output is ever written outside the chosen output folder.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from sandbox.world.errors import SandboxError


def safe_name(text: str) -> str:
    """``text`` as one safe path component.

    >>> safe_name("paper-line"), safe_name("../../escaped"), safe_name(""), safe_name("a/b c")
    ('paper-line', 'escaped', '_', 'a_b_c')
    """
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._")
    return name[:100] or "_"


def check_out_dir(path: Path, option: str = "--out") -> Path:
    """Check, before a run, that ``path`` can be (or is) a folder we can write into.

    Raises:
        SandboxError: ``path`` is a file, lies under a file, or is not writable.
    """
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        where = "is a file" if probe == path else f"lies under the file {str(probe)!r}"
        raise SandboxError(f"{option} {str(path)!r}: {where}, expected a folder")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise SandboxError(f"{option} {str(path)!r}: {str(probe)!r} is not writable")
    return path


def check_out_file(path: Path, option: str = "--out") -> Path:
    """Check, before the work, that the file ``path`` can be written.

    Raises:
        SandboxError: ``path`` is a folder, or its folder cannot be made.
    """
    if path.is_dir():
        raise SandboxError(f"{option} {str(path)!r}: is a folder, expected a file name")
    check_out_dir(path.parent, option)
    return path
