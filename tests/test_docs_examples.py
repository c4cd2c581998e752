"""The documentation's code examples run: every ``python`` block of the README and of
``docs/``, and every ``>>>`` example in the docstrings of ``sandbox`` and ``controllers``.

A block that cannot run as written is a documentation bug a user would hit first.
"""

from __future__ import annotations

import doctest
import importlib
import os
import re

import pytest

from tests.conftest import ROOT

_FENCE = re.compile(r"^```python\n(.*?)^```", re.DOTALL | re.MULTILINE)
_DOC_FILES = sorted([ROOT / "README.md", ROOT / "CONTRIBUTING.md", *(ROOT / "docs").glob("*.md")])


def _blocks() -> list[tuple[str, str]]:
    found = []
    for path in _DOC_FILES:
        for i, match in enumerate(_FENCE.finditer(path.read_text(encoding="utf-8"))):
            found.append((f"{path.relative_to(ROOT)}#{i + 1}", match.group(1)))
    return found


def _modules() -> list[str]:
    names = []
    for package in ("sandbox", "controllers"):
        for path in sorted((ROOT / package).rglob("*.py")):
            if ">>>" not in path.read_text(encoding="utf-8"):
                continue
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            names.append(".".join(parts))
    return names


def test_the_block_finder_sees_the_readme_examples() -> None:
    names = [name for name, _ in _blocks()]
    assert sum(name.startswith("README.md#") for name in names) >= 3


@pytest.mark.parametrize(("name", "code"), _blocks(), ids=[n for n, _ in _blocks()])
def test_documentation_block_runs(name: str, code: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the examples name levels/... relative to the repository
    exec(compile(code, name, "exec"), {"__name__": f"docs_example_{abs(hash(name))}"})


@pytest.mark.parametrize("module", _modules())
def test_docstring_examples_run(module: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    mod = importlib.import_module(module)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(mod, module) if t.examples]
    assert tests, f"{module} has '>>>' in its text but no doctest was found"
    for test in tests:
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {module}"
