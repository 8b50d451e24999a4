"""numba's cache for the compiled single-support loop, keyed by every source it embeds: the
float cores it calls (the SMART, the force sensor, the sliding-mode law and the outer-loop law)
and the loop's own files (a change to any of them recompiles the loop).
"""

from __future__ import annotations

from pathlib import Path

import numba

from biped_zmp.simulation.kernel_compile import CORE_SOURCES, stamp_sources

__all__ = [
    "single_support_jit",
    "single_support_jit_nrt_free",
    "single_support_jit_internal",
    "single_support_jit_inline",
]

_HERE = Path(__file__).resolve().parent
stamp_sources(
    [_HERE / "single_support_kernel.py"],
    [*CORE_SOURCES, _HERE / "single_support_jit.py", _HERE / "single_support_kernel.py"],
)

#: numba's ``njit`` with this loop's cache (no C-callable wrapper: nothing takes the loop's
#: functions as first-class values).
single_support_jit = numba.njit(cache=True, no_cfunc_wrapper=True)
#: The same without numba's reference counts on the arrays a function is given (one that
#: allocates nothing).
single_support_jit_nrt_free = numba.njit(cache=True, no_cfunc_wrapper=True, _nrt=False)
#: The same for a function that only compiled code calls and that allocates nothing: no
#: wrapper from Python objects, no reference counts on the arrays it is given.
single_support_jit_internal = numba.njit(
    cache=True, no_cfunc_wrapper=True, no_cpython_wrapper=True, _nrt=False
)
#: The same, inlined into its caller by numba (a function of one call site).
single_support_jit_inline = numba.njit(cache=True, no_cfunc_wrapper=True, inline="always")
