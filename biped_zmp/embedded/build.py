"""Compile a generated module with the system C compiler and call it from Python (ctypes).

:func:`compile_module` builds a shared library (or checks a compile as C99 or C++ with
``-Werror``); :class:`CController` loads it and steps it with the struct layouts of the
generated header.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np

from biped_zmp.embedded.codegen import (
    INPUT_FIELDS,
    OUTPUT_FIELDS,
    OUTPUT_INT_FIELDS,
    GeneratedModule,
    write_module,
)
from biped_zmp.util.validation import fail

__all__ = [
    "C_FLAGS",
    "CXX_FLAGS",
    "ModuleBuildError",
    "compiler",
    "run_compiler",
    "compile_module",
    "check_compiles",
    "CController",
]

#: The strict flags the module is generated to pass.
C_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
CXX_FLAGS = ("-x", "c++", "-std=c++11", "-Wall", "-Wextra", "-Werror", "-pedantic")


def compiler(name: str = "cc") -> str:
    """The path of the C (``cc``) or C++ (``g++``) compiler; OSError when there is none."""
    path = shutil.which(name)
    if path is None:
        raise OSError(f"no {name} on PATH: install a C compiler (Debian: apt-get install gcc g++)")
    return path


class ModuleBuildError(RuntimeError):
    """The compiler refused generated code: a defect of the generator, not a user error (the
    CLI reports user errors, ValueError and OSError, with exit code 2)."""


def run_compiler(cmd: list) -> None:
    """Run a compiler command line; ModuleBuildError with its messages when it fails."""
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise ModuleBuildError(f"{' '.join(cmd)} failed:\n{done.stderr.strip()}")


def check_compiles(source_dir, language: str = "c") -> None:
    """Compile ``biped_zmp_controller.c`` in ``source_dir`` to an object file with the
    strict flags as C99 (``language="c"``) or as C++ (``"c++"``, with ``g++``);
    ModuleBuildError with the compiler's messages on any warning."""
    src = Path(source_dir) / "biped_zmp_controller.c"
    if language == "c":
        cmd = [compiler("cc"), *C_FLAGS, "-O2", "-c", str(src)]
    elif language == "c++":
        cmd = [compiler("g++"), *CXX_FLAGS, "-O2", "-c", str(src)]
    else:
        fail("language", "'c' or 'c++'", language)
    run_compiler(cmd + ["-o", str(src.with_suffix(f".{language.replace('+', 'x')}.o"))])


def compile_module(module: GeneratedModule, build_dir, *, optimise: str = "-O2") -> Path:
    """Write ``module`` into ``build_dir`` and build ``libbzc.so`` from it (strict flags,
    ``-fPIC``, no fast-math: the same IEEE arithmetic as the kernel); its path."""
    build = Path(build_dir)
    write_module(module, build)
    lib = build / "libbzc.so"
    src = build / "biped_zmp_controller.c"
    run_compiler(
        [compiler("cc"), *C_FLAGS, optimise, "-fPIC", "-shared", str(src), "-o", str(lib), "-lm"]
    )
    return lib


def _struct(name: str, fields, real, ints=()) -> type:
    """A ctypes mirror: ``(field, entries)``, an array unless entries is None."""
    layout = [(f, real) if n is None else (f, real * n) for f, n in fields]
    layout += [(f, ctypes.c_int) if n is None else (f, ctypes.c_int * n) for f, n in ints]
    return type(name, (ctypes.Structure,), {"_fields_": layout})


def _io(fields) -> list:
    # The input and output structs: one entry is a scalar.
    return [(f, None if n == 1 else n) for f, n in fields]


class CController:
    """A compiled module loaded with ctypes: :meth:`reset`, :meth:`step`.

    The structs mirror the generated header (``module.state_fields`` and the input and
    output fields), so the caller's memory is the module's whole state.
    """

    def __init__(self, library, module: GeneratedModule):
        self.module = module
        real = ctypes.c_float if module.float32 else ctypes.c_double
        self.real = real
        self.Inputs = _struct("bzc_inputs", _io(INPUT_FIELDS), real)
        self.Outputs = _struct("bzc_outputs", _io(OUTPUT_FIELDS), real, _io(OUTPUT_INT_FIELDS))
        state_real = [(f, n) for f, n, kind in module.state_fields if kind == "real"]
        state_int = [(f, n) for f, n, kind in module.state_fields if kind == "int"]
        if [f for f, _, _ in module.state_fields] != [f for f, _ in state_real + state_int]:
            fail("GeneratedModule.state_fields", "reals first, then ints", module.state_fields)
        self.State = _struct("bzc_state", state_real, real, state_int)
        self.lib = ctypes.CDLL(str(library))
        self.lib.bzc_step.argtypes = [ctypes.c_void_p] * 3
        self.lib.bzc_step.restype = None
        self.lib.bzc_reset.argtypes = [ctypes.c_void_p, real, ctypes.c_void_p]
        self.lib.bzc_reset.restype = None
        self.lib.bzc_init.argtypes = [ctypes.c_void_p]
        self.lib.bzc_init.restype = None
        self.state = self.State()
        self.inputs = self.Inputs()
        self.outputs = self.Outputs()
        self._p = [ctypes.byref(self.state), ctypes.byref(self.inputs), ctypes.byref(self.outputs)]

    def init(self) -> None:
        """``bzc_init``."""
        self.lib.bzc_init(self._p[0])

    def reset(self, trunk_motor_rad: float, cell_force_N) -> None:
        """``bzc_reset`` at ``trunk_motor_rad`` with the cells reading ``cell_force_N``."""
        cells = (self.real * 2)(*[float(c) for c in cell_force_N])
        self.lib.bzc_reset(self._p[0], float(trunk_motor_rad), cells)

    def step(self, cells, motor, speeds, ankle, zmp_reference) -> object:
        """One ``bzc_step`` on these inputs; the outputs struct (overwritten next call)."""
        i = self.inputs
        i.cell_force_N[0], i.cell_force_N[1] = cells
        i.motor_rad[0], i.motor_rad[1] = motor
        i.motor_rad_per_s[0], i.motor_rad_per_s[1] = speeds
        i.ankle_reference[0], i.ankle_reference[1], i.ankle_reference[2] = ankle
        i.zmp_reference = zmp_reference
        self.lib.bzc_step(*self._p)
        return self.outputs

    def step_function(self):
        """(the raw ``bzc_step``, its three pointers): for a loop that fills ``inputs``
        itself and wants no Python call in between."""
        return self.lib.bzc_step, tuple(self._p)

    def output_vector(self) -> np.ndarray:
        """The outputs as (u1, u2, phi1, phi2, gamma_t, speed, accel, zmp, error, valid,
        region)."""
        o = self.outputs
        return np.array(
            [
                o.motor_voltage_V[0],
                o.motor_voltage_V[1],
                o.sliding_variables[0],
                o.sliding_variables[1],
                o.trunk_reference[0],
                o.trunk_reference[1],
                o.trunk_reference[2],
                o.zmp,
                o.zmp_error,
                o.contact_valid,
                float(o.active_region),
            ]
        )
