"""Types of the compiled physics step (cffi's module: ``_kernel_build.py``)."""

from typing import Any

ffi: Any
lib: Any
