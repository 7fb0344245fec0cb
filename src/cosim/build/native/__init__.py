"""Native FMUs: the units of ``models/`` generated as C and compiled, with no Python at run time.

:func:`build_native` traces each unit-form class (:mod:`cosim_units.description`), generates C
(:mod:`.codegen`: the equations inside the FMI template ``template.c`` with the table primitives of
``runtime.h``), compiles it with the system C compiler (``$CC``, default ``gcc``; linked with libm
only) and packs an FMU with the same file name, model name and model description as the pythonfmu
build (only ``needsExecutionTool`` and ``generationTool`` differ). See docs/native.md.
"""

from .build import build_native, compiler, native_dir

__all__ = ["build_native", "compiler", "native_dir"]
