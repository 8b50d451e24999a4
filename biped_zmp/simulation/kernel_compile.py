"""numba's side of the compiled loop: the cache keyed by every source the loop inlines, the
math a float core takes from numba, and the cascade's float cores compiled.

The cores are :mod:`biped_zmp.model.core`, the sliding-mode law of
:mod:`biped_zmp.controllers.inner_loop` and the outer-loop law of
:mod:`biped_zmp.controllers.zmp_controller`, rebound to numba's math.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numba
from numba.core import caching

from biped_zmp.controllers import inner_loop, zmp_controller
from biped_zmp.model import core
from biped_zmp.util.scalar import rebind

__all__ = [
    "CORE_SOURCES",
    "stamp_sources",
    "kernel_jit",
    "kernel_jit_inline",
    "kernel_jit_nrt_free",
    "kernel_jit_nrt_free_inline",
    "NUMBA_MATH",
    "NUMBA_CORE",
]


# ------------------------------------------------------------------ the numba cache
_HERE = Path(__file__).resolve().parent
_ROOT = _HERE.parent
#: The files the cores come from: every compiled function that calls a core embeds its code.
CORE_SOURCES = (
    _ROOT / "util" / "scalar.py",
    _ROOT / "model" / "core.py",
    _ROOT / "model" / "disturbances.py",
    _ROOT / "controllers" / "inner_loop.py",
    _ROOT / "controllers" / "zmp_controller.py",
    _ROOT / "controllers" / "outer_loop_law.py",
    _HERE / "kernel_compile.py",
)
# The stamp of each file whose compiled functions numba caches with this package's locators.
_STAMPS: dict = {}


def stamp_sources(files, sources) -> None:
    """Cache the compiled functions of ``files`` under the digest of ``sources``: numba stamps
    a cached function with its own file only, and a compiled function embeds the code of every
    function it calls, so a change to any of ``sources`` must recompile it."""
    digest = hashlib.sha256()
    for path in sources:
        digest.update(Path(path).read_bytes())
    for path in files:
        _STAMPS[str(Path(path).resolve())] = digest.hexdigest()


class _StampMixin:
    @classmethod
    def from_function(cls, py_func, py_file):
        stamp = _STAMPS.get(str(Path(py_file).resolve()))
        if stamp is None:
            return None
        locator = super().from_function(py_func, py_file)
        if locator is not None:
            locator.source_stamp = stamp
        return locator

    def get_source_stamp(self):
        return self.source_stamp


class _UserProvidedLocator(_StampMixin, caching.UserProvidedCacheLocator):
    pass


class _InTreeLocator(_StampMixin, caching.InTreeCacheLocator):
    pass


class _UserWideLocator(_StampMixin, caching.UserWideCacheLocator):
    pass


# The cores and the kernel's modules: one stamp over all of them.
_KERNEL_SOURCES = tuple(dict.fromkeys((*CORE_SOURCES, *sorted(_HERE.glob("kernel*.py")))))
stamp_sources(_KERNEL_SOURCES, _KERNEL_SOURCES)

for _locator in (_UserWideLocator, _InTreeLocator, _UserProvidedLocator):
    if _locator not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, _locator)

#: numba's ``njit`` with the package's cache (every kernel module compiles with it).  The
#: numpy error model: a division by zero gives IEEE inf or nan (which the loop's non-finite
#: guard reports) instead of a checked branch at every division, which costs 15 % of a plant
#: evaluation; every other result is the same bits.  No C-callable wrapper: nothing takes a
#: kernel function as a first-class value, and numba would compile one for every function.
kernel_jit = numba.njit(cache=True, error_model="numpy", no_cfunc_wrapper=True)
#: The same, inlined into its callers at numba's level: the tiny math helpers and the small
#: scalar functions of one core, typed again in each caller.
kernel_jit_inline = numba.njit(
    cache=True, error_model="numpy", no_cfunc_wrapper=True, inline="always"
)
#: The same without numba's reference-counted runtime (NRT): a function that allocates
#: nothing (its caller passes the scratch arrays) and counts no references on the arrays it
#: reads.  numba counts a reference on every array a call binds (the cores' views of the
#: state, the constants' arrays) with an atomic instruction and removes only the pairs inside
#: a block or a diamond; in the sample loop they cost 15 % of the time.
kernel_jit_nrt_free = numba.njit(cache=True, error_model="numpy", no_cfunc_wrapper=True, _nrt=False)
#: The same, inlined into its callers by LLVM (``alwaysinline``): the sample loop's code of
#: numba's own inlining, but each function typed and lowered once, not at every call site
#: (numba's inlining of the cores took two thirds of the loop's compile).
kernel_jit_nrt_free_inline = numba.njit(
    cache=True, error_model="numpy", no_cfunc_wrapper=True, _nrt=False, forceinline=True
)
_jit = kernel_jit


# ------------------------------------------------------------------ numba's math
@kernel_jit_inline
def _fmin(a, b):
    # Python's min(a, b): the first unless the second is smaller.
    return b if b < a else a


@kernel_jit_inline
def _fmax(a, b):
    return b if b > a else a


@kernel_jit_inline
def _where_greater(a, b, then_value, else_value):
    return then_value if a > b else else_value


@kernel_jit_inline
def _all_zero(x):
    return x == 0.0


#: The names a float core takes from its backend, compiled by numba.
NUMBA_MATH = {
    "sin": math.sin,
    "cos": math.cos,
    "sqrt": math.sqrt,
    "atan2": math.atan2,
    "asin": math.asin,
    "fmin": _fmin,
    "fmax": _fmax,
    "where_greater": _where_greater,
    "all_zero": _all_zero,
}
# The cores that allocate nothing compile without numba's runtime, each once, and LLVM inlines
# them into their callers; the small scalar ones and the one-call wrappers inline at numba's
# level into those (a compiled function of its own costs about 0.1 s, and numba's linker
# optimises a callee's code again in every caller up the chain).
_NUMBA_INLINED = {
    "sensor_calibrated",
    "sensor_filtered",
    "sensor_zmp",
    "region_of",
    "regulator_output",
    "smart_crank_angle",
    "smart_rocker_from_crank",
    "_rocker_swing",
    "_smart_closure",
    "deadzone",
    "joint_torque",
    "end_stop_torque",
    "motor_acceleration",
    "prototype",
    "prototype_tilted",
    "prototype_dynamics",
}
# Allocates its scratch when none is given.
_ALLOCATING = {"outer_loop_law"}


def _core_jit(fn):
    if fn.__name__ in _NUMBA_INLINED:
        return kernel_jit_inline(fn)
    if fn.__name__ in _ALLOCATING:
        return kernel_jit(fn)
    return kernel_jit_nrt_free_inline(fn)


#: Every core function of the cascade compiled by numba (``cache=True``).
NUMBA_CORE = rebind(
    core.CORE_FUNCTIONS + inner_loop.CORE_FUNCTIONS + zmp_controller.CORE_FUNCTIONS,
    NUMBA_MATH,
    wrap=_core_jit,
)
