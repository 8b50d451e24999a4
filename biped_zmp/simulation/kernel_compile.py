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

__all__ = ["kernel_jit", "kernel_jit_inline", "kernel_jit_nrt_free", "NUMBA_MATH", "NUMBA_CORE"]


# ------------------------------------------------------------------ the numba cache
def _package_sources() -> list:
    root = Path(__file__).resolve().parents[1]
    return [
        root / "util" / "scalar.py",
        root / "model" / "core.py",
        root / "model" / "disturbances.py",
        root / "controllers" / "inner_loop.py",
        root / "controllers" / "zmp_controller.py",
        root / "controllers" / "outer_loop_law.py",
        *sorted(Path(__file__).resolve().parent.glob("kernel*.py")),
    ]


def _sources_stamp() -> str:
    digest = hashlib.sha256()
    for path in _package_sources():
        digest.update(path.read_bytes())
    return digest.hexdigest()


_KERNEL_FILES = {str(p) for p in _package_sources()}
_STAMP = _sources_stamp()


class _StampMixin:
    # Numba stamps a cached function with its own file only; the compiled loop inlines the
    # cores of five other files and is spread over the kernel modules, so every one of them goes
    # into the stamp.
    def get_source_stamp(self):
        return _STAMP

    @classmethod
    def from_function(cls, py_func, py_file):
        if str(Path(py_file).resolve()) not in _KERNEL_FILES:
            return None
        return super().from_function(py_func, py_file)


class _UserProvidedLocator(_StampMixin, caching.UserProvidedCacheLocator):
    pass


class _InTreeLocator(_StampMixin, caching.InTreeCacheLocator):
    pass


class _UserWideLocator(_StampMixin, caching.UserWideCacheLocator):
    pass


for _locator in (_UserWideLocator, _InTreeLocator, _UserProvidedLocator):
    if _locator not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, _locator)

#: numba's ``njit`` with the package's cache (every kernel module compiles with it).  The
#: numpy error model: a division by zero gives IEEE inf or nan (which the loop's non-finite
#: guard reports) instead of a checked branch at every division, which costs 15 % of a plant
#: evaluation; every other result is the same bits.
kernel_jit = numba.njit(cache=True, error_model="numpy")
#: The same, inlined into its callers at numba's level: the small functions of arrays (or of
#: constants holding arrays) on the sample's path, whose every call otherwise costs atomic
#: reference counts on each array, and the tiny math helpers.
kernel_jit_inline = numba.njit(cache=True, error_model="numpy", inline="always")
#: The same without numba's reference-counted runtime (NRT): a function that allocates
#: nothing (its caller passes the scratch arrays) and counts no references on the arrays it
#: reads.  numba counts a reference on every array an inlined call binds (the cores' views of
#: the state, the constants' arrays) with an atomic instruction and removes only the pairs
#: inside a block or a diamond; in the sample loop they cost 15 % of the time.
kernel_jit_nrt_free = numba.njit(cache=True, error_model="numpy", _nrt=False)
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
# The cores inlined into their callers (see kernel_jit_inline); the plant, the SMART
# kinematics, the laws and the outer loop stay calls (inlining them multiplies the compile
# time for little: they take scalars).
_INLINED = {
    "sensor_calibrated",
    "sensor_filtered",
    "sensor_zmp",
    "sensor_rates",
    "region_of",
    "regulator_output",
    "smart_crank_angle",
    "smart_rocker_from_crank",
    "_rocker_swing",
    "_smart_closure",
    "smart_joint_ratio",
    "deadzone",
    "joint_torque",
    "end_stop_torque",
    "motor_acceleration",
    "prototype_dynamics",
    "prototype_dynamics_tilted",
    "prototype",
    "prototype_tilted",
    "estimated_motor_terms",
    "ankle_motor_trig",
    "estimated_motor_terms_at",
    "sliding_mode_law",
    "outer_loop_law",
    "outer_loop_law_into",
}


def _core_jit(fn):
    return (kernel_jit_inline if fn.__name__ in _INLINED else kernel_jit)(fn)


#: Every core function of the cascade compiled by numba (``cache=True``).
NUMBA_CORE = rebind(
    core.CORE_FUNCTIONS + inner_loop.CORE_FUNCTIONS + zmp_controller.CORE_FUNCTIONS,
    NUMBA_MATH,
    wrap=_core_jit,
)
