"""cffi build script of the compiled physics step, ``sandbox.backends.physics._kernel``.

``setup.py`` names it in ``cffi_modules``, so every install (editable or not) compiles
``_kernel_step.c`` into the package. The flags keep the C step's rounding that of the Python
functions it mirrors: no contraction of a * b + c into a fused multiply-add, and the C
library's sin and cos (the ones Python's ``math`` calls) rather than the compiler's.
"""

import sys
from pathlib import Path

from cffi import FFI

HERE = Path(__file__).resolve().parent
HEADER = (HERE / "_kernel_step.h").read_text(encoding="utf-8")
SOURCE = (HERE / "_kernel_step.c").read_text(encoding="utf-8")

UNIX_FLAGS = ["-ffp-contract=off", "-fno-builtin-sin", "-fno-builtin-cos", "-fno-builtin-sincos"]

ffibuilder = FFI()
ffibuilder.cdef(HEADER + 'extern "Python" double skid_hypot(double, double);')
ffibuilder.set_source(
    "sandbox.backends.physics._kernel",
    HEADER + SOURCE,
    extra_compile_args=["/fp:strict"] if sys.platform == "win32" else UNIX_FLAGS,
    libraries=[] if sys.platform == "win32" else ["m"],
)

if __name__ == "__main__":
    ffibuilder.compile(verbose=True)
