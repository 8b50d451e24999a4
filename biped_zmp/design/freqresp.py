"""Frequency responses of state-space systems on a whole grid at once, to find where a
response peaks before evaluating those few points as python-control does.

python-control evaluates C (jw I - A)^-1 B + D one frequency at a time (slycot ``tb05ad``
after one Hessenberg reduction), tens of microseconds per frequency in Python on grids of
thousands of points.  :func:`grid_response` reduces A to Hessenberg form once and runs the
per-frequency Hessenberg solves for every frequency together, with tb05ad's algorithm
(orthogonal reduction, elimination with partial pivoting between adjacent rows, back
substitution); :func:`screening_response` adds a bound on its difference from
python-control's numbers.  :func:`near_max` keeps the grid points that can hold the maximum, and
:func:`laub_points` evaluates them with python-control's own path, so a grid's maximum is
python-control's to the bit (``tests/test_freqresp.py``).
"""

from __future__ import annotations

import control as ct
import numpy as np
import scipy.linalg

__all__ = [
    "RECHECK",
    "screening_response",
    "screening_bound",
    "grid_response",
    "near_max",
    "laub_points",
]

#: Relative margin kept on top of the screening bound: points within it of the largest value
#: are evaluated again (python-control's own roundoff between neighbouring points).
RECHECK = 1e-6
#: The screen's bound, relative to the largest entry: the Hessenberg solves agree with
#: python-control (tb05ad's algorithm) to 3e-10 of it or better on the design chain's loops.
_SCREEN_BOUND = 1e-8


def screening_response(sys, omega) -> tuple[np.ndarray, float]:
    """sys(jw) on ``omega`` (outputs, inputs, frequencies) by :func:`grid_response`, and a
    bound on the difference of every entry from python-control's value (absolute)."""
    resp = grid_response(sys, omega)
    return resp, screening_bound(resp)


def screening_bound(resp: np.ndarray) -> float:
    """The bound of :func:`screening_response` for a response computed by
    :func:`grid_response` (or stacked from such responses)."""
    return _SCREEN_BOUND * float(np.max(np.abs(resp))) if resp.size else 0.0


def near_max(values: np.ndarray, bound: float) -> np.ndarray:
    """Indices of ``values`` (each within ``bound`` of the exact one) that can hold the
    exact maximum, with the :data:`RECHECK` margin; every index if any value is not finite."""
    if not np.all(np.isfinite(values)):
        return np.arange(values.size)
    top = values.max()
    return np.flatnonzero(values >= top - 2.0 * bound - RECHECK * abs(top))


def grid_response(sys, omega) -> np.ndarray:
    """sys(jw) for every w of ``omega`` [rad/s], shape (outputs, inputs, frequencies).

    A frequency at a pole gives inf or nan there (python-control warns and returns inf).
    """
    sys = sys if isinstance(sys, ct.StateSpace) else ct.ss(sys)
    s = 1j * np.asarray(omega, float).reshape(-1)
    p, m, n = sys.noutputs, sys.ninputs, sys.nstates
    d = np.asarray(sys.D, float)
    if n == 0:
        return np.repeat(d[:, :, None].astype(complex), s.size, axis=2)
    h, q = scipy.linalg.hessenberg(np.asarray(sys.A, float), calc_q=True)
    b = q.T @ np.asarray(sys.B, float)
    c = np.asarray(sys.C, float) @ q
    out = np.empty((p, m, s.size), complex)
    chunk = max(256, _CHUNK_ENTRIES // (n * n))
    for lo in range(0, s.size, chunk):
        x = _hessenberg_solve(h, b, s[lo : lo + chunk])
        out[:, :, lo : lo + chunk] = np.einsum("pn,nmf->pmf", c, x)
    return out + d[:, :, None]


#: Complex entries of U held at once (states^2 x frequencies solved together; 32 MB): fewer
#: frequencies per pass cost more numpy calls, more cost memory.
_CHUNK_ENTRIES = 2_000_000


def _hessenberg_solve(h: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(s I - H)^-1 B for upper Hessenberg H and every s, shape (n, m, len(s)): Gaussian
    elimination with partial pivoting, which for a Hessenberg matrix pivots between the row
    carried down from the step before and H's next row, then back substitution."""
    n, m = b.shape
    nf = s.size
    a = -h.astype(complex)
    upper = np.empty((n, n, nf), complex)  # U's rows, entries left of the diagonal unused
    rhs = np.empty((n, m, nf), complex)
    carry = np.repeat(a[0][:, None], nf, axis=1)  # (n - k, nf): row k of the eliminated matrix
    carry[0] += s
    carry_rhs = np.repeat(b[0][:, None].astype(complex), nf, axis=1)  # (m, nf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(n - 1):
            row = np.repeat(a[k + 1, k:][:, None], nf, axis=1)
            row[1] += s
            row_rhs = np.repeat(b[k + 1][:, None].astype(complex), nf, axis=1)
            # LAPACK's pivot size, |re| + |im| (izamax)
            c0, r0 = carry[0], row[0]
            swap = np.abs(r0.real) + np.abs(r0.imag) > np.abs(c0.real) + np.abs(c0.imag)
            if swap.any():
                pivot, other = np.where(swap, row, carry), np.where(swap, carry, row)
                pivot_rhs = np.where(swap, row_rhs, carry_rhs)
                other_rhs = np.where(swap, carry_rhs, row_rhs)
            else:
                pivot, other, pivot_rhs, other_rhs = carry, row, carry_rhs, row_rhs
            upper[k, k:] = pivot
            rhs[k] = pivot_rhs
            factor = other[0] / pivot[0]
            carry = other[1:] - factor * pivot[1:]
            carry_rhs = other_rhs - factor * pivot_rhs
        upper[n - 1, n - 1] = carry[0]
        rhs[n - 1] = carry_rhs
        x = np.empty((n, m, nf), complex)
        for k in range(n - 1, -1, -1):
            acc = rhs[k] - np.einsum("jf,jmf->mf", upper[k, k + 1 :], x[k + 1 :])
            x[k] = acc / upper[k, k]
    return x


def laub_points(sys: ct.StateSpace, first_omega: float, omega) -> np.ndarray:
    """sys(jw) at ``omega`` to the bits python-control gives when ``first_omega`` is the
    first frequency of the array it is called with: slycot ``tb05ad`` reduces A at the
    first frequency (job ``NG``) and reuses the reduced matrices for the others (``NH``).
    Shape (outputs, inputs, len(omega))."""
    omega = np.asarray(omega, float).reshape(-1)
    out = np.asarray(sys.horner(1j * np.r_[first_omega, omega]))
    # the first frequency itself is the reducing call's value
    out[:, :, 1:][:, :, omega == first_omega] = out[:, :, :1]
    return out[:, :, 1:]
