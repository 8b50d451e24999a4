"""Nelder-Mead on Python lists: scipy's ``minimize(method="Nelder-Mead")`` step for step and to
the same bits, without its per-iteration array set-up.

mu's lower-bound search (:mod:`biped_zmp.design.certificates_mu`) runs hundreds of thousands
of steps on 3-9 parameters, where scipy's small-array operations cost more than the
objective.  Every arithmetic operation here is the one scipy's vectorised code does on each
element (IEEE float64, correctly rounded, no fused multiply-add), in the same order; the
simplex is sorted the same way (a Python sort where the values are distinct, numpy's argsort
where they tie or are not finite, so ties fall as scipy lets them).  ``tests/
test_nelder_mead.py`` checks the results against scipy's to the bit.
"""

from __future__ import annotations

import math
from operator import add

import numpy as np

__all__ = ["nelder_mead"]

# scipy's coefficients for adaptive=False: reflection, expansion, contraction, shrink
_RHO, _CHI, _PSI, _SIGMA = 1, 2, 0.5, 0.5
_NONZDELT, _ZDELT = 0.05, 0.00025


def _order(fsim: list) -> list:
    """The permutation ``np.argsort(fsim)`` gives."""
    if len(set(fsim)) == len(fsim) and all(map(math.isfinite, fsim)):
        return sorted(range(len(fsim)), key=fsim.__getitem__)
    return np.argsort(np.asarray(fsim, float)).tolist()


def nelder_mead(func, x0, *, maxiter: int, xatol: float, fatol: float):
    """Minimise ``func`` (a list of floats -> float) from ``x0``.

    The same iterates as ``scipy.optimize.minimize(func, x0, method="Nelder-Mead",
    options={"maxiter": maxiter, "xatol": xatol, "fatol": fatol})`` (no bounds, no function
    call limit).  Returns ``(x, fun)``: the best vertex (a float64 array) and ``np.min`` of the
    simplex's values, as scipy's ``res.x`` and ``res.fun``.
    """
    x0 = [float(v) for v in np.asarray(x0, float).reshape(-1)]
    n = len(x0)
    sim = [x0]
    for k in range(n):
        y = list(x0)
        y[k] = (1 + _NONZDELT) * y[k] if y[k] != 0 else _ZDELT
        sim.append(y)
    fsim = [float(func(list(v))) for v in sim]
    for _ in range(2):  # scipy sorts the first simplex twice
        order = _order(fsim)
        sim = [sim[i] for i in order]
        fsim = [fsim[i] for i in order]
    expand, outside, inside = 1 + _RHO * _CHI, 1 + _PSI * _RHO, 1 - _PSI
    rho_chi, psi_rho = _RHO * _CHI, _PSI * _RHO
    iterations = 1
    while iterations < maxiter:
        # np.max(...) <= tol is every value <= tol (a nan fails both); the values' test
        # first, as it is n comparisons against the points' n^2 (both have to hold)
        best, f0 = sim[0], fsim[0]
        if all(abs(f0 - f) <= fatol for f in fsim[1:]) and all(
            abs(a - b) <= xatol for v in sim[1:] for a, b in zip(v, best)
        ):
            break
        # np.add.reduce(sim[:-1], 0) adds the rows in order
        total = sim[0]
        for v in sim[1:-1]:
            total = list(map(add, total, v))
        xbar = [t / n for t in total]
        worst = sim[-1]
        xr = [(1 + _RHO) * b - _RHO * w for b, w in zip(xbar, worst)]
        fxr = float(func(list(xr)))
        shrink = False
        if fxr < fsim[0]:
            xe = [expand * b - rho_chi * w for b, w in zip(xbar, worst)]
            fxe = float(func(list(xe)))
            if fxe < fxr:
                sim[-1], fsim[-1] = xe, fxe
            else:
                sim[-1], fsim[-1] = xr, fxr
        elif fxr < fsim[-2]:
            sim[-1], fsim[-1] = xr, fxr
        elif fxr < fsim[-1]:
            xc = [outside * b - psi_rho * w for b, w in zip(xbar, worst)]
            fxc = float(func(list(xc)))
            if fxc <= fxr:
                sim[-1], fsim[-1] = xc, fxc
            else:
                shrink = True
        else:
            xcc = [inside * b + _PSI * w for b, w in zip(xbar, worst)]
            fxcc = float(func(list(xcc)))
            if fxcc < fsim[-1]:
                sim[-1], fsim[-1] = xcc, fxcc
            else:
                shrink = True
        if shrink:
            s0 = sim[0]
            for j in range(1, n + 1):
                sim[j] = [a + _SIGMA * (v - a) for a, v in zip(s0, sim[j])]
                fsim[j] = float(func(list(sim[j])))
        iterations += 1
        order = _order(fsim)
        sim = [sim[i] for i in order]
        fsim = [fsim[i] for i in order]
    fun = math.nan if any(f != f for f in fsim) else min(fsim)
    return np.array(sim[0], float), fun
