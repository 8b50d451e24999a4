"""Structured singular value of the ZMP loop: the upper bound over frequency from SLICOT AB13MD
(slycot ``ab13md``, D-G scalings for mixed real/complex blocks), a lower bound from a
worst-case search that returns the perturbation it found, and dkpy's LMI mu as a cross-check
(Caballero et al. 2004, sec. 7.2; the structure is :mod:`biped_zmp.design.certificates_structure`).

The lower bound is certified by construction: every value is 1/||Delta|| of a Delta in the
structure with det(I - M Delta) = 0, checked before it is kept. How the search works and how
the bounds compare: ``docs/robustness.md``.
"""

from __future__ import annotations

import cmath
import math
import warnings
from dataclasses import dataclass, field

import control as ct
import dkpy
import numpy as np
import scipy.optimize
import slycot
from numpy.linalg import _umath_linalg

from biped_zmp.design.certificates_structure import Block
from biped_zmp.design.nelder_mead import nelder_mead
from biped_zmp.util.validation import check_choice, check_int, fail

__all__ = [
    "MU_GRID_RAD_S",
    "UPPER_STRIDE",
    "UPPER_KEEP",
    "LOWER_BOUND_POINTS",
    "MuResult",
    "frequency_samples",
    "mu_upper_bound",
    "mu_lower_bound_at",
    "mu_analysis",
    "dkpy_mu",
    "dkpy_cross_check",
]

#: Frequencies of the upper bound [rad/s]: the loop band to past the 0.9 ms loop's Nyquist
#: frequency (3491 rad/s) is not needed: W_G T has rolled off by 1e3 rad/s.
MU_GRID_RAD_S = np.logspace(-2.0, 3.0, 400)
#: The upper bound is computed on every UPPER_STRIDE-th grid point, then on every point around
#: each coarse local maximum within UPPER_KEEP of the largest (:func:`_upper_on_grid`).
UPPER_STRIDE = 4
UPPER_KEEP = 0.9
#: Points of the (costlier) lower-bound search, spread over the same band, plus the upper
#: bound's peak.
LOWER_BOUND_POINTS = 36
#: A frequency is left out of the peak's lower bound (``lower_bound="peak"``) when its upper
#: bound is this much (relative) below the best lower bound found: the search's values are
#: certified lower bounds of mu (I - M Delta singular to 1e-6), so it cannot beat that one.
_PEAK_SKIP_MARGIN = 1e-2


def frequency_samples(sys, omega) -> np.ndarray:
    """N(jw) as an array (outputs, inputs, frequencies)."""
    resp = np.asarray(ct.frequency_response(sys, np.asarray(omega, float)).complex)
    return resp.reshape(sys.noutputs, sys.ninputs, -1)


def _square(m: np.ndarray, blocks) -> tuple[np.ndarray, list, list]:
    """M padded with zero columns so every block is square (AB13MD needs square blocks), with
    its block sizes and types (1 real, 2 complex). A zero column adds a row of Delta that
    drives nothing, so mu is unchanged."""
    cols, col = [], 0
    sizes, types = [], []
    for b in blocks:
        n = max(b.inputs, b.outputs)
        c = np.zeros((m.shape[0], n), complex)
        c[:, : b.inputs] = m[:, col : col + b.inputs]
        col += b.inputs
        cols.append(c)
        sizes.append(n)
        types.append(1 if b.kind == "real" else 2)
    # The rows are z; pad them the same way.
    rows, row = [], 0
    full = np.hstack(cols)
    for b, n in zip(blocks, sizes):
        r = np.zeros((n, full.shape[1]), complex)
        r[: b.outputs] = full[row : row + b.outputs]
        row += b.outputs
        rows.append(r)
    return np.vstack(rows), sizes, types


def mu_upper_bound(m_omega: np.ndarray, blocks) -> np.ndarray:
    """AB13MD's upper bound at each frequency of ``m_omega`` (z x w x n_w)."""
    out = np.empty(m_omega.shape[2])
    for k in range(m_omega.shape[2]):
        z, sizes, types = _square(m_omega[:, :, k], blocks)
        # Cold starts only: slycot 0.7.1's warm start (the x argument) from the neighbouring
        # frequency can hang AB13MD on this loop; a cold call takes about a millisecond.
        bound, _d, _g, _x = slycot.ab13md(
            np.ascontiguousarray(z), np.asarray(sizes, np.int64), np.asarray(types, np.int64)
        )
        out[k] = float(bound)
    return out


# ------------------------------------------------------------------------ the lower bound
class _Search:
    """Perturbations of the structure, parametrised, with one block's scalar eliminated.

    Each block is delta * a b^H (a: its w directions, b: its z directions; 1 for a scalar
    block); delta is complex (|delta| <= 1) or real (in [-1, 1]). With every block but the
    last complex one fixed, det(I - alpha M Delta) = 0 is affine in the last delta: by the
    determinant lemma it needs delta_last = 1/(alpha b^H (I - alpha M Delta_0)^-1 M a).
    """

    def __init__(self, m: np.ndarray, blocks):
        self.m = m
        self.blocks = list(blocks)
        complex_idx = [i for i, b in enumerate(self.blocks) if b.kind != "real"]
        if not complex_idx:
            fail("blocks", "at least one complex block (a lower bound needs one)", "all real")
        self.last = complex_idx[-1]
        w0 = np.cumsum([0] + [b.inputs for b in self.blocks])
        z0 = np.cumsum([0] + [b.outputs for b in self.blocks])
        self.w_slices = [slice(int(a), int(b)) for a, b in zip(w0[:-1], w0[1:])]
        self.z_slices = [slice(int(a), int(b)) for a, b in zip(z0[:-1], z0[1:])]
        # parameters: per free block, delta (1 real or 2: magnitude, phase) and directions
        self.layout = []
        n = 0
        for i, b in enumerate(self.blocks):
            k_delta = 0 if i == self.last else (1 if b.kind == "real" else 2)
            k_dir = (2 * b.inputs if b.inputs > 1 else 0) + (2 * b.outputs if b.outputs > 1 else 0)
            self.layout.append((n, k_delta, k_dir))
            n += k_delta + k_dir
        self.n_params = n
        self._eye = np.eye(m.shape[0])[None]
        last = self.blocks[self.last]
        self._m_a = m[:, self.w_slices[self.last].start] if last.inputs == 1 else None
        self._z_last = self.z_slices[self.last].start if last.outputs == 1 else None
        # reach_one's structure: (parameter index, delta parameters, w, z) of each scalar
        # block but the last, when every block but the last is scalar and the last's input
        # is one channel (else None: reach_one uses reach).
        self._scalar_columns = None
        if self._m_a is not None and all(
            b.inputs == 1 and b.outputs == 1 for i, b in enumerate(self.blocks) if i != self.last
        ):
            self._scalar_columns = [
                (n, kd, self.w_slices[i].start, self.z_slices[i].start)
                for i, (n, kd, _) in enumerate(self.layout)
                if i != self.last
            ]
        self._m_columns = [m[:, k].tolist() for k in range(m.shape[1])]
        self._eye_complex = np.eye(m.shape[0], dtype=complex)
        # reach_one's fill of I - alpha M Delta_0: per scalar block, its parameters, its
        # column of M with the identity's entries beside (row, M entry, identity entry), z
        self._fill = None
        if self._scalar_columns is not None:
            self._fill = [
                (
                    n,
                    kd,
                    z,
                    [(r, c, 1.0 if r == z else 0.0) for r, c in enumerate(self._m_columns[w])],
                )
                for n, kd, w, z in self._scalar_columns
            ]
        # and the last block's z channels with its direction's parameters, when it has more
        # than one (the performance block)
        self._last_z = list(range(self.z_slices[self.last].start, self.z_slices[self.last].stop))
        n_last, _, _ = self.layout[self.last]
        ka = 2 * last.inputs if last.inputs > 1 else 0
        self._direction_params = slice(n_last + ka, n_last + ka + 2 * last.outputs)

    @staticmethod
    def _unit(v: np.ndarray, size: int) -> np.ndarray:
        """Unit complex vectors (batch, size) from 2*size real parameters."""
        if size == 1:
            return np.ones((v.shape[0], 1), complex)
        c = v[:, :size] + 1j * v[:, size:]
        norm = np.linalg.norm(c, axis=1, keepdims=True)
        return c / np.where(norm > 0, norm, 1.0)

    def perturbation(self, theta: np.ndarray):
        """(Delta_0 batch (nb, w, z), a_last (nb, w), b_last (nb, z), deltas (nb, blocks))."""
        nb = theta.shape[0]
        nw, nz = self.m.shape[1], self.m.shape[0]
        delta0 = np.zeros((nb, nw, nz), complex)
        a_last = np.zeros((nb, nw), complex)
        b_last = np.zeros((nb, nz), complex)
        deltas = np.zeros((nb, len(self.blocks)), complex)
        for i, (b, (n, kd, kdir)) in enumerate(zip(self.blocks, self.layout)):
            p = theta[:, n : n + kd + kdir]
            ws, zs = self.w_slices[i], self.z_slices[i]
            if i == self.last:
                # A scalar block's direction is 1: written as such, not as a product with 1.
                ka = 2 * b.inputs if b.inputs > 1 else 0
                a_last[:, ws] = 1.0 if b.inputs == 1 else self._unit(p[:, :ka], b.inputs)
                b_last[:, zs] = 1.0 if b.outputs == 1 else self._unit(p[:, ka:], b.outputs)
                continue
            if kd == 1:
                d = np.sin(p[:, 0]) + 0j
            else:  # kd == 2: every block but the last has its scalar
                d = np.abs(np.sin(p[:, 0])) * np.exp(1j * p[:, 1])
            deltas[:, i] = d
            if b.inputs == 1 and b.outputs == 1:
                delta0[:, ws.start, zs.start] = d
                continue
            q = p[:, kd:]
            ka = 2 * b.inputs if b.inputs > 1 else 0
            a = self._unit(q[:, :ka], b.inputs)
            bz = self._unit(q[:, ka:], b.outputs)
            delta0[:, ws, zs] = d[:, None, None] * a[:, :, None] * bz.conj()[:, None, :]
        return delta0, a_last, b_last, deltas

    def reach(self, theta: np.ndarray, alpha: float) -> np.ndarray:
        """alpha |b^H (I - alpha M Delta_0)^-1 M a| (>= 1: destabilising at size alpha)."""
        delta0, a, b, _ = self.perturbation(theta)
        lhs = self._eye - alpha * np.einsum("zw,bwy->bzy", self.m, delta0)
        if self._m_a is not None:  # M a is M's column when a is 1 (a scalar block's input)
            rhs = np.broadcast_to(self._m_a, (theta.shape[0], self._m_a.size))
        else:
            rhs = np.einsum("zw,bw->bz", self.m, a)
        try:
            x = np.linalg.solve(lhs, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            return np.full(theta.shape[0], np.inf)
        if self._z_last is not None:  # b^H x is x's entry when b is 1
            return alpha * np.abs(x[:, self._z_last])
        return alpha * np.abs(np.einsum("bz,bz->b", b.conj(), x))

    def reach_one(self, theta, alpha: float) -> float:
        """:meth:`reach` of one parameter vector (an array or a list), to the same bits
        (``tests/test_certificates.py``): Nelder-Mead calls it one point at a time, where the
        batch's set-up was most of its cost.  Delta_0 of scalar blocks has one entry per
        column, so M Delta_0 is M's columns times the scalars, in Python's complex arithmetic
        (which gives ``einsum``'s bits; numpy's elementwise complex multiply differs from both
        in the last bit); the solve is numpy's (LAPACK's ``zgesv``) without its error-state
        set-up.  The last block's unit direction is :meth:`_unit`'s, operation for operation
        (:func:`_unit_direction`).  Structures with a block of more than one channel before
        the last are left to :meth:`reach`."""
        fill = self._fill
        if fill is None:
            return float(self.reach(np.asarray(theta, float)[None], alpha)[0])
        p = theta if isinstance(theta, list) else np.asarray(theta, float).tolist()
        lhs = self._eye_complex.copy()
        for n, kd, z, column in fill:
            if kd == 1:
                d = math.sin(p[n]) + 0j
            else:
                d = abs(math.sin(p[n])) * cmath.exp(1j * p[n + 1])
            for r, c, one in column:
                lhs[r, z] = one - alpha * (c * d)
        x = _solve_vector(lhs, self._m_a)
        xs = x.tolist()
        if not all(map(cmath.isfinite, xs)):  # singular, or not finite: numpy's path decides
            return float(self.reach(np.asarray(p, float)[None], alpha)[0])
        # |.| as numpy's (Python's abs of a complex rounds differently in the last bit)
        if self._z_last is not None:
            return float(alpha * np.abs(x[self._z_last]))
        # b^H x over the last block's z channels (its unit direction b as _unit makes it).
        direction = _unit_direction(p[self._direction_params])
        if direction is None:
            return float(self.reach(np.asarray(p, float)[None], alpha)[0])
        q = 0j
        for u, z in zip(direction, self._last_z):
            q = q + u.conjugate() * xs[z]
        return float(alpha * np.abs(np.complex128(q)))

    def delta_matrix(self, theta: np.ndarray, alpha: float):
        """The full perturbation (w x z) of size alpha that the parameters give, and each
        block's scalar."""
        delta0, a, b, deltas = self.perturbation(theta[None])
        nz = self.m.shape[0]
        lhs = np.eye(nz) - alpha * self.m @ delta0[0]
        q = b[0].conj() @ np.linalg.solve(lhs, self.m @ a[0])
        d_last = 1.0 / (alpha * q)
        deltas = deltas[0].copy()
        deltas[self.last] = d_last
        full = alpha * (delta0[0] + d_last * np.outer(a[0], b[0].conj()))
        return full, alpha * deltas


def _solve_vector(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(a, b)`` for one complex matrix and vector: the same gufunc (LAPACK's
    ``zgesv``) without ``solve``'s checks and error-state set-up, which cost twice the solve
    on these 3-5 row matrices.  A singular ``a`` gives NaN here instead of LinAlgError (and
    numpy's invalid-value warning unless the caller ignores it, as the search does once
    around all its solves)."""
    return _umath_linalg.solve1(a, b, signature="DD->D")


def _fma(x: float, y: float, z: float) -> float:
    """x y + z rounded once (exact in integers, then Python's correctly rounded integer
    division): the fused multiply-add of numpy's SIMD complex multiply."""
    if x == 0.0 or y == 0.0:
        return x * y + z
    nx, dx = x.as_integer_ratio()
    ny, dy = y.as_integer_ratio()
    nz, dz = z.as_integer_ratio()
    return (nx * ny * dz + nz * dx * dy) / (dx * dy * dz)


def _numpy_abs2():
    """How numpy's complex multiply rounds (c^H c).real on this machine: fused (its SIMD
    loops with FMA), plain (re re + im im), or neither (None: the one-point reach then
    leaves the direction to numpy)."""
    v = np.random.default_rng(0).uniform(-4.0, 4.0, (2, 256))
    c = v[0] + 1j * v[1]
    got = (c.conj() * c).real.tolist()
    pairs = list(zip(v[0].tolist(), v[1].tolist()))
    fused = [_fma(a, a, b * b) for a, b in pairs]
    plain = [a * a + b * b for a, b in pairs]
    if got == fused:
        return lambda a, b: _fma(a, a, b * b)
    if got == plain:
        return lambda a, b: a * a + b * b
    return None


_ABS2 = _numpy_abs2()


_BELOW_HUGE = (1e150).__gt__  # x < 1e150 (False for nan)


def _unit_direction(v: list):
    """:meth:`_Search._unit` of one vector of 2 size parameters (size 2), as Python complex
    numbers with the same bits: (c^H c).real per entry as numpy's complex multiply rounds it
    (:func:`_numpy_abs2`); add.reduce of two entries is their sum; c / norm is numpy's
    complex division by norm + 0j.  None where numpy's own path should decide (a parameter
    not finite or huge, another size, an unknown rounding)."""
    if len(v) != 4 or _ABS2 is None or not all(map(_BELOW_HUGE, map(abs, v))):
        return None
    re, im = v[:2], v[2:]
    squares = [_ABS2(a, b) for a, b in zip(re, im)]
    norm = math.sqrt(squares[0] + squares[1])
    if not norm > 0:
        norm = 1.0
    # numpy's complex division (Smith's) by (norm, 0): ratio 0, scale 1 / norm
    scale = 1.0 / (norm + 0.0 * 0.0)
    return [complex((a + b * 0.0) * scale, (b - a * 0.0) * scale) for a, b in zip(re, im)]


def _best_reach(search: _Search, alpha: float, rng, start, n_samples: int):
    theta = rng.uniform(-math.pi, math.pi, size=(n_samples, search.n_params))
    if start is not None:
        theta[0] = start
    values = search.reach(theta, alpha)
    i = int(np.nanargmax(values))
    best, x_best = float(values[i]), theta[i]
    if best < 1.0 and search.n_params:
        # scipy's Nelder-Mead to the bit (maxiter 40 n, xatol 1e-5, fatol 1e-7); a singular
        # solve is NaN, which reach_one hands to numpy's path
        with np.errstate(invalid="ignore"):
            x, fun = nelder_mead(
                lambda t: -search.reach_one(t, alpha),
                x_best,
                maxiter=40 * search.n_params,
                xatol=1e-5,
                fatol=1e-7,
            )
        if -fun > best:
            best, x_best = float(-fun), x
    return best, x_best


def mu_lower_bound_at(m: np.ndarray, blocks, upper: float, *, seed: int = 0, n_samples=96):
    """Lower bound of mu(M) from a worst-case search, and the perturbation that attains it.

    Searches for the smallest alpha at which some Delta of size alpha (every block's scalar
    within alpha) makes I - M Delta singular: random parameters, then Nelder-Mead on the
    best, inside a bisection on alpha started at 1/``upper``. Returns ``(lower, deltas)``,
    ``deltas`` each block's scalar of that Delta (None if nothing was found: lower 0).
    """
    search = _Search(m, blocks)
    rng = np.random.default_rng(seed)
    if not (upper > 0 and math.isfinite(upper)):
        return 0.0, None
    lo, hi, found = 0.0, 1.0 / upper, None
    start = None
    for _ in range(40):  # bracket: grow alpha until a destabilising Delta is found
        value, theta = _best_reach(search, hi, rng, start, n_samples)
        if value >= 1.0:
            found = (hi, theta)
            break
        lo, hi, start = hi, hi * 1.25, theta
    if found is None:
        return 0.0, None
    start = found[1]
    for _ in range(14):
        if hi - lo < 2e-4 * hi:
            break
        mid = 0.5 * (lo + hi)
        value, theta = _best_reach(search, mid, rng, start, n_samples // 2)
        if value >= 1.0:
            hi, found, start = mid, (mid, theta), theta
        else:
            lo = mid
    alpha, theta = found
    full, deltas = search.delta_matrix(theta, alpha)
    # The certificate: I - M Delta is singular and every block is inside the ball of size alpha.
    smin = np.linalg.svd(np.eye(m.shape[0]) - m @ full, compute_uv=False)[-1]
    sizes = np.abs(deltas)
    if smin > 1e-6 * max(1.0, np.linalg.norm(m, 2) * alpha) or np.any(sizes > alpha * (1 + 1e-6)):
        return 0.0, None
    real = [b.kind == "real" for b in blocks]
    if np.any(np.abs(deltas[real].imag) > 1e-9 * alpha):
        return 0.0, None
    return 1.0 / float(np.max(sizes)), deltas


@dataclass(frozen=True, eq=False)
class MuResult:
    """mu of one loop for one block structure: both bounds over frequency and the peak."""

    test: str  # "robust_stability" or "robust_performance"
    blocks: tuple  # block names
    nominal_stable: bool
    omega_rad_s: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)  # AB13MD, on omega_rad_s (the grid points evaluated)
    lower_omega_rad_s: np.ndarray = field(repr=False)
    lower: np.ndarray = field(repr=False)  # on lower_omega_rad_s
    peak: float  # max of the upper bound (inf if the nominal loop is unstable)
    peak_rad_s: float
    lower_peak: float
    lower_peak_rad_s: float
    worst_perturbation: dict  # block name -> complex scalar of the worst Delta found

    @property
    def margin(self) -> float:
        """1/mu peak: the largest scaling of every block's bound the loop is proven to take."""
        return 1.0 / self.peak if self.peak > 0 else math.inf

    @property
    def passes(self) -> bool:
        return self.nominal_stable and self.peak < 1.0

    def summary(self) -> dict:
        return {
            "test": self.test,
            "blocks": list(self.blocks),
            "nominal_stable": self.nominal_stable,
            "peak": self.peak,
            "peak_rad_s": self.peak_rad_s,
            "margin": self.margin,
            "lower_peak": self.lower_peak,
            "lower_peak_rad_s": self.lower_peak_rad_s,
            "passes": self.passes,
            "worst_perturbation": {
                k: {"re": v.real, "im": v.imag, "abs": abs(v)}
                for k, v in self.worst_perturbation.items()
            },
        }


def _refined_peak(sys_resp, blocks, omega, i: int, value: float, known=None):
    """Golden-section refinement of the upper bound's peak ``value`` at ``omega[i]`` between
    its grid neighbours.  ``known`` (a dict, optional) receives every bound evaluated,
    by frequency."""
    lo = math.log10(omega[max(i - 1, 0)])
    hi = math.log10(omega[min(i + 1, omega.size - 1)])
    if hi <= lo:
        return float(value), float(omega[i])
    known = {} if known is None else known

    def bound(x):
        w = float(10.0**x)
        known[w] = float(mu_upper_bound(sys_resp([w]), blocks)[0])
        return known[w]

    res = scipy.optimize.minimize_scalar(
        lambda x: -bound(x),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-6},
    )
    if -res.fun > value:
        return float(-res.fun), float(10.0**res.x)
    return float(value), float(omega[i])


def _upper_on_grid(sys_resp, blocks, omega, stride: int, keep: float):
    """The upper bound on every ``stride``-th point of ``omega`` (and its last), then on every
    point of ``omega`` between the neighbours of each coarse local maximum within ``keep`` of
    the largest: the grid's own maximum, at a quarter of the AB13MD calls.

    Returns the indices into ``omega`` evaluated (sorted) and the bound there.  The grid's
    maximum is found exactly when it lies next to such a coarse maximum, i.e. when no peak
    narrower than ``stride`` grid steps rises from below ``keep`` of the largest coarse value
    above it (mu of these loops varies over decades, the grid has 80 points per decade;
    ``tests/test_certificates.py`` checks the shipped loops against the whole grid).
    """
    n = omega.size
    coarse = np.unique(np.r_[np.arange(0, n, max(1, int(stride))), n - 1])
    values = dict(zip(coarse.tolist(), mu_upper_bound(sys_resp(omega[coarse]), blocks)))
    v = np.array([values[int(i)] for i in coarse])
    finite = v[np.isfinite(v)]
    top = finite.max() if finite.size else math.nan
    fill = set()
    for k in range(coarse.size):
        left = v[k - 1] if k > 0 else -math.inf
        right = v[k + 1] if k + 1 < coarse.size else -math.inf
        if v[k] >= keep * top and v[k] >= left and v[k] >= right:
            lo, hi = coarse[max(k - 1, 0)], coarse[min(k + 1, coarse.size - 1)]
            fill.update(range(int(lo), int(hi) + 1))
    fill = sorted(fill - set(values))
    if fill:
        values.update(zip(fill, mu_upper_bound(sys_resp(omega[fill]), blocks)))
    idx = np.array(sorted(values))
    return idx, np.array([values[int(i)] for i in idx], float)


def mu_analysis(
    n_sys,
    blocks,
    *,
    test: str = "robust_stability",
    omega=MU_GRID_RAD_S,
    lower_points: int = LOWER_BOUND_POINTS,
    seed: int = 0,
    lower_bound: str = "curve",
) -> MuResult:
    """mu of ``n_sys`` (z x w, blocks in order) over frequency: AB13MD and the worst-case search.

    Parameters
    ----------
    n_sys : StateSpace
        The loop with the blocks pulled out (:func:`~biped_zmp.design.certificates_structure.
        loop_interconnection`), channels in ``blocks`` order.
    blocks : sequence of Block
    omega : array
        Grid of the upper bound [rad/s].
    lower_points : int
        Frequencies of the lower-bound search (log-spaced over ``omega``), plus the peak.
    lower_bound : {"curve", "peak", "none"}
        "curve": the search at every one of those frequencies; "peak": only where it can give
        the largest lower bound (the same ``lower_peak`` and worst perturbation, the others
        left out of ``lower``); "none": no search (``lower_peak`` nan).
    """
    blocks = list(blocks)
    lower_points = check_int("lower_points", lower_points, 1)
    check_choice("lower_bound", lower_bound, ("curve", "peak", "none"))
    if (
        sum(b.outputs for b in blocks) != n_sys.noutputs
        or sum(b.inputs for b in blocks) != n_sys.ninputs
    ):
        fail(
            "blocks",
            f"channels matching the system ({n_sys.noutputs} z, {n_sys.ninputs} w)",
            [(b.name, b.outputs, b.inputs) for b in blocks],
        )
    omega = np.asarray(omega, float)
    poles = np.linalg.eigvals(n_sys.A) if n_sys.nstates else np.array([])
    stable = bool(np.all(poles.real < 0))
    names = tuple(b.name for b in blocks)
    if not stable:
        nan = np.full(omega.size, np.nan)
        return MuResult(
            test,
            names,
            False,
            omega,
            nan,
            omega[:1],
            nan[:1],
            math.inf,
            math.nan,
            math.inf,
            math.nan,
            {},
        )

    def resp(w):
        return frequency_samples(n_sys, w)

    idx_up, upper = _upper_on_grid(resp, blocks, omega, UPPER_STRIDE, UPPER_KEEP)
    # The bound by frequency: a frequency's response does not depend on the others asked
    # with it (python-control evaluates each alone after one reduction), nor AB13MD's bound
    # on it, so a point evaluated for the grid or the refinement is not evaluated again.
    known = dict(zip(omega[idx_up].tolist(), upper.tolist()))
    j = int(np.argmax(upper))
    peak, w_peak = _refined_peak(resp, blocks, omega, int(idx_up[j]), upper[j], known)
    if lower_bound == "none":
        return MuResult(
            test, names, True, omega[idx_up], upper, omega[:0], upper[:0], peak, w_peak,
            math.nan, math.nan, {},
        )  # fmt: skip
    idx = np.unique(np.linspace(0, omega.size - 1, lower_points).round().astype(int))
    w_low = np.unique(np.concatenate([omega[idx], [w_peak]]))
    m_low = resp(w_low)
    todo = [w for w in w_low.tolist() if w not in known]  # ascending, as python-control returns
    if todo:
        known.update(zip(todo, mu_upper_bound(resp(todo), blocks).tolist()))
    up_low = np.array([known[w] for w in w_low.tolist()])
    lower = np.full(w_low.size, math.nan)
    found = {}
    # Largest upper bound first: with lower_bound="peak", a point whose upper bound is below
    # the best lower bound found cannot hold the largest lower bound, and is not searched.
    for k in sorted(range(w_low.size), key=lambda k: -up_low[k]):
        if lower_bound == "peak" and up_low[k] * (1.0 + _PEAK_SKIP_MARGIN) < np.nanmax(
            lower, initial=-math.inf
        ):
            continue
        lower[k], found[k] = mu_lower_bound_at(m_low[:, :, k], blocks, up_low[k], seed=seed + k)
    searched = np.flatnonzero(~np.isnan(lower))
    worst = {}
    best = -1.0
    for k in searched.tolist():
        if found[k] is not None and lower[k] > best:
            best = lower[k]
            worst = {n: complex(d) for n, d in zip(names, found[k])}
    w_low, lower = w_low[searched], lower[searched]
    j = int(np.argmax(lower))
    return MuResult(
        test,
        names,
        True,
        omega[idx_up],
        upper,
        w_low,
        lower,
        peak,
        w_peak,
        float(lower[j]),
        float(w_low[j]),
        worst,
    )


# ------------------------------------------------------------------------ dkpy cross-check
def dkpy_mu(m_omega: np.ndarray, blocks) -> np.ndarray:
    """dkpy's LMI mu (``SsvLmiBisection``, Clarabel) with every block complex.

    dkpy 0.1.9 has no real blocks (its D-scalings raise NotImplementedError for them), so a
    real block is given to it as complex: compare with AB13MD on the same relaxed structure.
    """
    structure = [dkpy.ComplexFullBlock(b.inputs, b.outputs) for b in blocks]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mu, _dl, _dr, info = dkpy.SsvLmiBisection(n_jobs=None, initial_guess=20.0).compute_ssv(
            m_omega, structure
        )
    if mu is None or np.any([v is None for v in np.atleast_1d(mu)]):
        raise RuntimeError(f"dkpy mu failed: {info.get('status')}")
    return np.asarray(mu, float)


def dkpy_cross_check(n_sys, blocks, omega) -> dict:
    """AB13MD and dkpy on the complex relaxation of ``blocks`` at ``omega``.

    Returns ``{"omega_rad_s", "ab13md", "dkpy", "max_relative_difference",
    "peak_relative_difference"}``.
    """
    relaxed = [
        Block(b.name, "complex" if b.kind == "real" else b.kind, b.inputs, b.outputs)
        for b in blocks
    ]
    m = frequency_samples(n_sys, omega)
    ub = mu_upper_bound(m, relaxed)
    dk = dkpy_mu(m, relaxed)
    rel = np.abs(dk - ub) / np.maximum(ub, 1e-12)
    return {
        "omega_rad_s": np.asarray(omega, float).tolist(),
        "ab13md": ub.tolist(),
        "dkpy": dk.tolist(),
        "max_relative_difference": float(rel.max()),
        "peak_relative_difference": float(abs(dk.max() - ub.max()) / ub.max()),
    }
