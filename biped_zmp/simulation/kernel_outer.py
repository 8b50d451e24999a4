"""The compiled loop's outer-loop step: the ZMP error through the discretised regulators and
the switched outer-loop law (Caballero et al. 2004, sec. 6), once per 0.9 ms sample.

The law itself is :func:`biped_zmp.controllers.zmp_controller.outer_loop_law` compiled; the
regulator's state update is the discrete state-space product of
:meth:`ZmpHinfController.regulator_matrices`.
"""

from __future__ import annotations

from biped_zmp.simulation.kernel_compile import NUMBA_CORE, kernel_jit

__all__ = ["outer_loop_step"]

# A module-level name: numba resolves globals, not attributes of a namespace.
_outer_law = NUMBA_CORE.outer_loop_law


@kernel_jit
def outer_loop_step(
    O, N, M, Dv, n_reg, xr, z, T, sign, k_ff, zmp_ref, accel, zmp, ankle_speed, tg, ts, active
):
    """The trunk set point (position, speed, acceleration) and region after the sample at
    which the filtered ZMP is ``zmp``; updates the regulator state ``xr`` in place (``z``:
    scratch of ``n_reg + 3``).  Reads only pre-update values (Drake's discrete semantics)."""
    error = sign * (zmp_ref - zmp)
    ff_term = k_ff * ankle_speed
    if n_reg:
        z[:n_reg] = xr
        z[n_reg] = error
        v0, v1 = 0.0, 0.0
        for j in range(n_reg + 1):
            v0 += N[0, j] * z[j]
            v1 += N[1, j] * z[j]
    else:
        v0, v1 = Dv[0] * error, Dv[1] * error
    ng, ns, nactive, dv0, dv1 = _outer_law(O, tg, ts, active, ff_term, v0, v1)
    if n_reg:
        z[n_reg + 1] = dv0
        z[n_reg + 2] = dv1
        for i in range(n_reg):
            acc = 0.0
            for j in range(n_reg + 3):
                acc += M[i, j] * z[j]
            xr[i] = acc
    na = (ns - ts) / T if accel else 0.0
    return ng, ns, na, nactive
