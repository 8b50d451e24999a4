"""numba's cache for the compiled single-support loop, keyed by every source it inlines.

numba stamps a cached function with its own file only; the single-support loop inlines the
float cores of the SMART, the force sensor, the sliding-mode law and the outer-loop law, so
each of those files goes into the stamp (a change to any of them recompiles the loop).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba
from numba.core import caching

__all__ = ["single_support_jit"]


def _sources() -> list:
    root = Path(__file__).resolve().parents[1]
    here = Path(__file__).resolve().parent
    return [
        root / "util" / "scalar.py",
        root / "model" / "core.py",
        root / "controllers" / "inner_loop.py",
        root / "controllers" / "zmp_controller.py",
        root / "controllers" / "outer_loop_law.py",
        here / "kernel_compile.py",
        here / "single_support_jit.py",
        here / "single_support_kernel.py",
    ]


_FILES = {str(p) for p in _sources()}
_OWN = {str(Path(__file__).resolve().parent / "single_support_kernel.py")}


def _stamp() -> str:
    digest = hashlib.sha256()
    for path in _sources():
        digest.update(path.read_bytes())
    return digest.hexdigest()


_STAMP = _stamp()


class _Stamped:
    def get_source_stamp(self):
        return _STAMP

    @classmethod
    def from_function(cls, py_func, py_file):
        if str(Path(py_file).resolve()) not in _OWN:
            return None
        return super().from_function(py_func, py_file)


class _UserProvided(_Stamped, caching.UserProvidedCacheLocator):
    pass


class _InTree(_Stamped, caching.InTreeCacheLocator):
    pass


class _UserWide(_Stamped, caching.UserWideCacheLocator):
    pass


for _locator in (_UserWide, _InTree, _UserProvided):
    if _locator not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, _locator)

#: numba's ``njit`` with this loop's cache.
single_support_jit = numba.njit(cache=True)
