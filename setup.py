"""Build hooks: the shipped levels, and the compiled physics step.

``levels/`` stays the single source of truth in the repository; the wheel (and any
non-editable install) carries a copy of its ``*.toml`` files as package data, where
``sandbox.world.shipped`` finds them. The physics backend's step is compiled from C by
cffi (``sandbox/backends/physics/_kernel_build.py``). Everything else is configured in
pyproject.toml.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildWithLevels(build_py):
    """``build_py`` that also copies ``levels/*.toml`` into ``sandbox/levels/``."""

    def run(self) -> None:
        """Build the package as usual, then add the levels."""
        super().run()
        source = Path(__file__).resolve().parent / "levels"
        target = Path(self.build_lib) / "sandbox" / "levels"
        target.mkdir(parents=True, exist_ok=True)
        for level in sorted(source.glob("*.toml")):
            self.copy_file(str(level), str(target / level.name))


setup(
    cmdclass={"build_py": BuildWithLevels},
    cffi_modules=["sandbox/backends/physics/_kernel_build.py:ffibuilder"],
)
