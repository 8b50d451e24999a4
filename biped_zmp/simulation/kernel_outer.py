"""The compiled loop's outer-loop step: the ZMP error through the switched outer-loop law
(Caballero et al. 2004, secs. 9-10), once per 0.9 ms sample, for one run or for the batched
path's copies.

The law is :func:`biped_zmp.controllers.outer_loop_law.outer_loop_law` compiled, on the
constants of :meth:`ZmpHinfController.law_constants` (any number of regions).
"""

from __future__ import annotations

import numpy as np

from biped_zmp.simulation.kernel_compile import NUMBA_CORE, kernel_jit, kernel_jit_inline

__all__ = ["outer_loop_step", "outer_loop_copies"]

# A module-level name: numba resolves globals, not attributes of a namespace.
_outer_law = NUMBA_CORE.outer_loop_law
# The law with its scratch given (allocates nothing: the loop runs without numba's runtime).
_outer_law_into = NUMBA_CORE.outer_loop_law_into


@kernel_jit_inline
def outer_loop_step(
    O, xr, x_next, work, t, T, sign, k_ff, zmp_ref, accel, zmp, ankle_speed, tg, ts, active
):
    """The trunk set point (position, speed, acceleration) and region after the sample at
    time ``t`` at which the filtered ZMP is ``zmp``; updates the regulator state ``xr`` in
    place (``x_next``: scratch of its size, ``work``: of at least the largest regulator's
    order).  Reads only pre-update values (Drake's discrete
    semantics)."""
    error = sign * (zmp_ref - zmp)
    ng, ns, nactive = _outer_law_into(
        O, t, tg, ts, active, k_ff * ankle_speed, error, xr, x_next, work
    )
    for i in range(xr.shape[0]):
        xr[i] = x_next[i]
    na = (ns - ts) / T if accel else 0.0
    return ng, ns, na, nactive


@kernel_jit
def outer_loop_copies(O, t, accel, trunk, active, ff, e, xr, trunk_new, active_new, xr_new):
    """The law for every copy of a batch (column ``c`` of ``trunk`` (3, copies), ``xr``
    (states, copies); ``active`` a float per copy) into the ``*_new`` arrays."""
    n = xr.shape[0]
    x = np.empty(n)
    x_next = np.empty(n)
    work = np.empty(O.m)
    for c in range(e.shape[0]):
        for i in range(n):
            x[i] = xr[i, c]
        g, s, a = _outer_law(
            O, t, trunk[0, c], trunk[1, c], int(active[c]), ff[c], e[c], x, x_next, work
        )
        for i in range(n):
            xr_new[i, c] = x_next[i]
        trunk_new[0, c] = g
        trunk_new[1, c] = s
        trunk_new[2, c] = (s - trunk[1, c]) / O.T if accel else 0.0
        active_new[c] = a
