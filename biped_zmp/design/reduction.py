"""Balanced stochastic truncation (BST) model reduction, as SLICOT ``AB09HD`` / MATLAB ``bstmr``.

Reduces the ninth-order H-infinity ZMP controller (Caballero et al. 2004, sec. 7.2, eq. 15)
to sixth order (eq. 16). Neither python-control nor slycot wraps AB09HD, so the square-root
algorithm is implemented here in numpy/scipy; parameter names follow AB09HD (``alpha``:
stability boundary of the kept part, ``beta``: absolute/relative weighting). The checks
against AB09HD's worked example, eq. 15 -> eq. 16 and the references: ``docs/reduction.md``.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

__all__ = ["StochasticTruncationResult", "stochastic_balanced_truncation"]

#: Default regularisation, relative to the peak gain of the part being reduced,
#: used when ``beta=None`` and the feedthrough ``D`` is singular (e.g. D = 0).
DEFAULT_BETA_REL = 1e-4

#: Default stability margin, relative to ``max(1, max|eig(A)|)``, used when
#: ``alpha=None``: poles with ``Re(p) >= -DEFAULT_ALPHA_REL * scale`` are treated
#: as unstable/marginal (like the default offset of MATLAB's ``stabsep``).
DEFAULT_ALPHA_REL = 1e-8

#: Phase-matrix Hankel singular values above ``1 - UNIT_HSV_TOL`` are treated
#: as equal to one (they stem from right-half-plane zeros and must be kept).
UNIT_HSV_TOL = 1e-8

#: Phase-matrix Hankel singular values below ``MIN_HSV_REL * s_1`` are treated
#: as zero when checking that ``order`` does not exceed the minimal order (the
#: Gramian factors are computed from symmetric eigendecompositions, whose
#: rounding shows up as singular values of order sqrt(eps) * s_1).
MIN_HSV_REL = 1e-7

#: Accepted relative residual of the Riccati equation (scaled by max(1, |A|)).
RICCATI_RES_TOL = 1e-10

#: Relative regularisations tried in turn when ``beta=None`` and D is singular
#: (the first one whose Riccati equation is solved accurately is used).
_AUTO_BETA_REL = (DEFAULT_BETA_REL, 1e-3, 1e-2, 1e-1)

_MARGINAL_MODES = ("split", "factor")


@dataclass(frozen=True)
class StochasticTruncationResult:
    """Result of :func:`stochastic_balanced_truncation`.

    Attributes
    ----------
    reduced : control.StateSpace
        Reduced model of McMillan degree ``order``; same input/output signal
        names as the input system.  The unreduced (alpha-unstable) states come
        first, followed by the stochastically balanced truncated states.
    hankel_singular_values : numpy.ndarray
        Hankel singular values of the phase matrix of the reduced (alpha-stable,
        possibly factored, see ``marginal``) part, in decreasing order; all lie
        in [0, 1].  Values equal to one come from right-half-plane zeros.
    error_bound : float
        A-priori bound ``prod_{i>r} (1 + s_i)/(1 - s_i) - 1`` over the truncated
        singular values, as documented for SLICOT AB09HD and MATLAB ``bstmr``.
        What it bounds depends on ``beta`` and ``marginal``; see
        :func:`stochastic_balanced_truncation`, section *Error bound*.
    order : int
        McMillan degree of ``reduced`` (unreduced states included).
    n_unreduced : int
        Number of states kept unreduced (poles with ``Re(p) >= alpha``).
    alpha : float
        Stability boundary actually used.
    beta : float
        Regularisation actually used (0 for pure relative-error BST).
    marginal : str
        How the unreduced poles were handled (``"split"`` or ``"factor"``).
    """

    reduced: control.StateSpace
    hankel_singular_values: np.ndarray
    error_bound: float
    order: int
    n_unreduced: int = 0
    alpha: float = 0.0
    beta: float = 0.0
    marginal: str = "split"


# --------------------------------------------------------------------------
# Small numerical helpers
# --------------------------------------------------------------------------


def _psd_factor(X):
    """Return ``L`` with ``X = L @ L.T`` for a symmetric positive semidefinite X."""
    X = 0.5 * (X + X.T)
    w, V = np.linalg.eigh(X)
    w = np.clip(w, 0.0, None)
    return V * np.sqrt(w)


def _peak_gain(A, B, C, D):
    """Peak of the largest singular value of G(jw), estimated on a log grid.

    Only used to scale the default ``beta`` and the rank test on ``D``, so an
    estimate is sufficient.
    """
    n = A.shape[0]
    peak = float(np.linalg.norm(D, 2)) if D.size else 0.0
    if n == 0:
        return peak
    lam = np.abs(np.linalg.eigvals(A))
    lo = max(min(lam.min(), 1.0) / 100.0, 1e-8) if lam.size else 1e-3
    hi = max(lam.max(), 1.0) * 100.0
    w = np.concatenate(([0.0], np.logspace(np.log10(lo), np.log10(hi), 400)))
    eye = np.eye(n)
    for wk in w:
        try:
            G = C @ np.linalg.solve(1j * wk * eye - A, B) + D
        except np.linalg.LinAlgError:  # pole exactly at jw (e.g. integrator at 0)
            continue
        peak = max(peak, float(np.linalg.norm(G, 2)))
    return peak


def _stable_unstable_split(A, B, C, alpha):
    """Additive decomposition G = G1 + G2 by ordered real Schur form.

    Returns ``(A1, B1, C1, A2, B2, C2)`` where ``A1`` has all eigenvalues with
    real part < alpha and ``A2`` the others (AB09HD step 1).
    """
    n = A.shape[0]
    T, Z, ns = sla.schur(A, output="real", sort=lambda re, im: re < alpha)
    Bt = Z.T @ B
    Ct = C @ Z
    A11, A12, A22 = T[:ns, :ns], T[:ns, ns:], T[ns:, ns:]
    if 0 < ns < n:
        # A11 X - X A22 + A12 = 0 decouples the two blocks.
        X = sla.solve_sylvester(A11, -A22, -A12)
    else:
        X = np.zeros((ns, n - ns))
    B1 = Bt[:ns] - X @ Bt[ns:]
    B2 = Bt[ns:]
    C1 = Ct[:, :ns]
    C2 = C1 @ X + Ct[:, ns:]
    return A11, B1, C1, A22, B2, C2


def _phase_matrix_gramians(A, B, C, D, beta):
    """Gramians of the BST (AB09HD / Green 1988) for a stable (A, B, C, D).

    With ``Dt = [D, beta*I]`` and ``Phi = Dt Dt^T = D D^T + beta^2 I`` (> 0):

    * ``P``: controllability Gramian, ``A P + P A^T + B B^T = 0``;
    * ``Bw = P C^T + B D^T`` (input matrix of the spectral factor W);
    * ``Q``: stabilising solution of the stochastic-realization Riccati equation
      ``A^T Q + Q A + (C - Bw^T Q)^T Phi^{-1} (C - Bw^T Q) = 0``, i.e. the
      observability Gramian of the phase matrix ``W^{-~} G``.

    ``sqrt(eig(P Q))`` are the phase-matrix Hankel singular values (<= 1).
    """
    n = A.shape[0]
    p = C.shape[0]
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    P = 0.5 * (P + P.T)
    Phi = D @ D.T + beta**2 * np.eye(p)
    Bw = P @ C.T + B @ D.T

    # Written in the standard form of scipy (extended-pencil solver, which does
    # not invert Phi and so copes with small beta):
    #   A^T Q + Q A - (Q Bw + S) R^{-1} (Bw^T Q + S^T) + 0 = 0,
    # with S = -C^T and R = -Phi.  The pencil balancing of scipy helps for
    # small beta but can fail for non-minimal systems, so both variants are
    # tried and the solution with the smaller residual is kept.
    def residual(X):
        K = C - Bw.T @ X
        return np.linalg.norm(A.T @ X + X @ A + K.T @ np.linalg.solve(Phi, K))

    best, best_res, errors = None, np.inf, []
    for balanced in (True, False):
        try:
            X = sla.solve_continuous_are(A, Bw, np.zeros((n, n)), -Phi, s=-C.T, balanced=balanced)
        except (np.linalg.LinAlgError, ValueError) as exc:
            errors.append(str(exc))
            continue
        X = 0.5 * (X + X.T)
        if not np.all(np.isfinite(X)):
            continue
        res = residual(X)
        if res < best_res:
            best, best_res = X, res
    if best is None:
        raise ValueError(
            "the spectral-factor Riccati equation of the BST has no stabilising "
            "solution (the system, or [G, beta*I], has zeros on or too close to "
            "the imaginary axis, or D is too close to singular); try a larger "
            f"beta (current beta={beta:g}): {'; '.join(errors)}"
        )
    Q = best
    scale = max(
        np.linalg.norm(Q), np.linalg.norm(C.T @ np.linalg.solve(Phi, C)), np.finfo(float).tiny
    )
    if best_res > RICCATI_RES_TOL * scale * max(1.0, np.linalg.norm(A)):
        raise ValueError(
            "the spectral-factor Riccati equation of the BST is too ill-conditioned "
            f"(relative residual {best_res / scale:.2e}); try a larger beta "
            f"(current beta={beta:g})"
        )
    if beta == 0.0 and p == C.shape[0] == B.shape[1] and n > 0:
        # Consistency check (square G, D invertible): the zeros of the spectral
        # factor W, eig(A - Bw Phi^{-1} (C - Bw' Q)), must be the zeros of G,
        # eig(A - B D^{-1} C), with right-half-plane ones mirrored.  A
        # mismatch means that the Hamiltonian eigenvalues were computed
        # inaccurately (e.g. slow zeros clustered near s = 0 next to fast poles),
        # in which case the Hankel singular values and the bound are wrong.
        z_g = np.linalg.eigvals(A - B @ np.linalg.solve(D, C))
        z_exp = np.where(z_g.real < 0, z_g, -np.conj(z_g))
        z_w = np.linalg.eigvals(A - Bw @ np.linalg.solve(Phi, C - Bw.T @ Q))
        cost = np.abs(z_exp[:, None] - z_w[None, :])
        rows, cols = linear_sum_assignment(cost)
        err = cost[rows, cols] / (np.abs(z_exp[rows]) + 1e-6 * max(1.0, np.linalg.norm(A, 2)))
        if err.max() > 1e-2:
            raise ValueError(
                "the BST spectral factorization is numerically inaccurate for this system "
                f"(zeros of the spectral factor off by up to {100 * err.max():.2g} % from the "
                "zeros of G; typically slow zeros close to s = 0 next to fast poles); the Hankel "
                "singular values and the error bound would be unreliable. Rescale time or "
                "pass beta > 0"
            )
    return P, Q


def _bst_stable(A, B, C, D, beta):
    """Square-root BST factors of a stable system: (hsv, Lc, Lo, U, Vt)."""
    P, Q = _phase_matrix_gramians(A, B, C, D, beta)
    Lc = _psd_factor(P)
    Lo = _psd_factor(Q)
    U, s, Vt = np.linalg.svd(Lo.T @ Lc)
    return s, Lc, Lo, U, Vt


def _poly_matrix(coeffs, A):
    """Evaluate the polynomial with (highest-first) ``coeffs`` at the matrix A."""
    out = np.zeros_like(A)
    eye = np.eye(A.shape[0])
    for c in coeffs:
        out = out @ A + c * eye
    return out


def _check_finite(name, M):
    if not np.all(np.isfinite(M)):
        raise ValueError(
            f"sys.{name} contains NaN or infinite entries; all state-space matrices must be finite"
        )


# --------------------------------------------------------------------------
# Public function
# --------------------------------------------------------------------------


def stochastic_balanced_truncation(sys, order, *, alpha=None, beta=None, marginal="split"):
    r"""Reduce a continuous-time LTI system by balanced stochastic truncation.

    Square-root balanced stochastic truncation (BST; Desai-Pal, Green 1988,
    Safonov-Chiang 1988) as in SLICOT ``AB09HD`` (``JOB='B'``, ``DICO='C'``,
    ``EQUIL='N'``, ``ORDSEL='F'``) and MATLAB ``bstmr``.  Used to reduce the
    paper's ninth-order H-infinity ZMP controller (Caballero et al. 2004,
    sec. 7.2, eq. 15) to sixth order (eq. 16).

    Algorithm, for the alpha-stable part ``G1 = (A, B, C, D)`` (p x m):

    1. ``P``: controllability Gramian, ``A P + P A' + B B' = 0``.
    2. ``Phi = D D' + beta^2 I`` and ``Bw = P C' + B D'``; the stable
       minimum-phase spectral factor ``W`` (``W~ W = G1 G1~ + beta^2 I``) has
       input matrix ``Bw``.
    3. ``Q``: stabilising solution of the Riccati equation of the stochastic
       realization, ``A'Q + QA + (C - Bw'Q)' Phi^{-1} (C - Bw'Q) = 0``; it is
       the observability Gramian of the (all-pass part of the) phase matrix
       ``W^{-~} G1``.
    4. ``P = Lc Lc'``, ``Q = Lo Lo'``, ``Lo' Lc = U S V'``; ``S = diag(s_i)``
       are the phase-matrix Hankel singular values, ``0 <= s_i <= 1``.
    5. Square-root balancing and truncation to ``r`` states:
       ``Tr = Lc V1 S1^{-1/2}``, ``Tl = S1^{-1/2} U1' Lo'``;
       ``G1r = (Tl A Tr, Tl B, C Tr, D)`` (stochastically balanced).

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time system.  Must be square (p == m) unless ``beta > 0``.
    order : int
        McMillan degree of the reduced model, **including** the unreduced
        (alpha-unstable) poles: ``max(1, nu) <= order <= n - 1`` where ``n`` is
        the number of states of ``sys`` and ``nu`` the number of poles with
        ``Re(p) >= alpha``.  Phase-matrix singular values equal to one (from
        right-half-plane zeros) cannot be truncated, so ``order - nu`` must
        also be at least their number.
    alpha : float, optional
        Stability boundary (SLICOT ``ALPHA``), ``alpha <= 0``: poles with
        ``Re(p) < alpha`` form the part that is reduced; the others (unstable,
        integrators, and near-integrators if ``alpha`` is chosen below them)
        are kept exactly.  Default ``-1e-8 * max(1, max|eig(A)|)``, so only
        unstable and (numerically) imaginary-axis poles are kept.  For the
        paper's controller (pole at -0.02, eq. 15) pass e.g. ``alpha=-0.1`` to
        keep the near-integrator (eq. 16 has an exact integrator instead).
    beta : float, optional
        Absolute/relative error weighting (SLICOT ``BETA``), ``beta >= 0``.
        For ``beta > 0`` the BST is applied to ``[G, beta*I]`` instead of
        ``G``, which makes ``Phi = D D' + beta^2 I`` positive definite; this is
        the standard fix for **strictly proper** or rank-deficient-``D``
        systems, for which pure BST is undefined.  ``beta = 0`` is pure
        relative-error BST and needs ``D`` square and nonsingular.  Default
        (``None``): 0 if ``D`` is square and nonsingular (smallest singular
        value > sqrt(eps) times the peak gain), otherwise
        ``DEFAULT_BETA_REL = 1e-4`` times the peak gain (estimated on a
        frequency grid) of the part being reduced; if the Riccati equation is
        then not solved accurately, 1e-3, 1e-2 and 1e-1 times the peak gain
        are tried in turn (the value used is returned in the result).  A
        smaller beta makes the method closer to relative-error reduction but
        the Riccati equation worse conditioned (for relative degree one the
        spectral factor gets a zero near ``-|C B| / beta``); a large beta tends
        to ordinary (absolute-error) balanced truncation.
    marginal : {"split", "factor"}, optional
        How the poles with ``Re(p) >= alpha`` are handled.

        ``"split"`` (default, as AB09HD and ``bstmr``): additive decomposition
        ``G = G1 + G2`` (ordered Schur form and a Sylvester equation), with
        ``G1`` alpha-stable (keeping ``D``) and ``G2`` the rest; ``G1`` is
        reduced and ``Gr = G1r + G2``.

        ``"factor"`` (SISO only): multiplicative decomposition
        ``G(s) = Gb(s) / pi(s)``, ``pi`` the monic polynomial with the ``k``
        kept poles as roots.  Needs relative degree ``>= k`` (so that ``Gb`` is
        proper); ``Gb`` (realised as ``(A1, B1, C1 pi(A1), C A^{k-1} B)`` on the
        stable block) is reduced and ``Gr = Gbr / pi``.  Because the common
        factor cancels in ``G^{-1}(G - Gr) = Gb^{-1}(Gb - Gbr)`` the error
        bound is then a true relative-error bound for ``G`` itself; and for a
        strictly proper ``G`` of relative degree ``k`` ``Gb`` is biproper, so no
        regularisation is needed.  For the paper's controller this means
        ``C = K N / ((s + 0.02) D)`` and reducing the biproper ``K N / D``; it
        reproduces the printed eq. 16 (poles and zeros within ~2 %, with the
        kept pole at -0.02 instead of eq. 16's exact integrator).  The paper
        does not say how it handled the near-integrator.

    Returns
    -------
    StochasticTruncationResult
        ``reduced``, ``hankel_singular_values`` (of the phase matrix of the
        reduced part, decreasing), ``error_bound``, ``order`` and the
        parameters actually used.

    Raises
    ------
    ValueError
        If ``sys`` has NaN/inf entries, is discrete-time, is non-square with
        ``beta`` not > 0, has singular ``D`` with ``beta=0``; if ``order`` is not
        an integer in the allowed range; if no pole has ``Re(p) < alpha``
        (nothing can be split off and reduced); if ``alpha > 0`` or ``beta < 0``;
        if ``marginal="factor"`` is used on a non-SISO system or one whose
        relative degree is smaller than the number of kept poles; if ``order``
        would truncate a unit singular value (right-half-plane zero) or
        exceeds the minimal order; or if the Riccati equation cannot be solved
        accurately (residual check, and for ``beta = 0`` a check that the
        zeros of the spectral factor are the mirrored zeros of G).

    Notes
    -----
    **Error bound.**  With ``s_{r+1} >= ... >= s_ns`` the truncated phase-matrix
    Hankel singular values, ``bound = prod (1 + s_i)/(1 - s_i) - 1`` and, on the
    imaginary axis (AB09HD: ``||inv(conj(W)) (G1 - G1r)||_inf <= bound``):

    * ``beta = 0`` and either no kept poles or ``marginal="factor"``:
      relative error ``max_w ||G(jw)^{-1} (G(jw) - Gr(jw))|| <= bound`` (and
      the multiplicative error with ``Gr^{-1}``), because ``W(jw)^* W(jw) =
      G(jw) G(jw)^*`` for square G.
    * ``beta > 0``: the weighting is ``W~W = G G~ + beta^2 I``; for SISO
      ``|G - Gr| <= bound * sqrt(|G|^2 + beta^2)`` -- relative where
      ``|G| >> beta``, absolute (``<= bound * beta``) where ``|G| << beta``
      (e.g. at high frequency for strictly proper G).  With
      ``marginal="factor"`` this holds for ``Gb = G pi``, i.e.
      ``|G - Gr| <= bound * sqrt(|G|^2 + beta^2 / |pi|^2)``.
    * ``marginal="split"`` with kept poles: ``G`` is replaced by the stable part
      ``G1`` in the weighting (``G - Gr = G1 - G1r``), so the bound is relative
      to ``G1``, not to ``G``.

    **Non-minimum-phase systems.**  BST stays defined (``W`` is the
    minimum-phase spectral factor, ``|W(jw)| = |G(jw)|``); every
    right-half-plane zero of G1 gives a phase-matrix singular value equal to
    one (with ``beta > 0``: close to one) and is preserved as a RHP zero of the
    reduced model.  The relative error is bounded pointwise on the jw-axis,
    i.e. in L-infinity: ``G^{-1}(G - Gr)`` is then an unstable transfer
    function, so it is not an H-infinity bound, and G must have no zeros on
    the jw-axis (for those the Riccati equation has no stabilising solution
    unless ``beta > 0``).

    **Strictly proper systems** (D = 0; eq. 15 has 8 zeros and 9 poles): pure
    BST is undefined (``Phi = D D'`` singular).  Either pass/let default
    ``beta > 0`` (SLICOT AB09HD ``BETA``: reduce ``[G, beta*I]``, drop the
    ``beta*I`` column), or, for SISO systems whose relative degree equals the
    number of kept poles, use ``marginal="factor"``.

    The input/output signal names of ``sys`` are kept on ``reduced``.

    References
    ----------
    M. Green, "Balanced stochastic realizations", Lin. Alg. Appl. 98 (1988)
    211-247.  M. G. Safonov and R. Y. Chiang, "Model reduction for robust
    control: a Schur relative error method", Int. J. Adapt. Control Signal
    Process. 2 (1988) 259-272.  SLICOT AB09HD documentation
    (SLICOT/SLICOT-Reference ``doc/AB09HD.html``).  Caballero et al. 2004,
    sec. 7.2, eqs. 15-16.
    """
    # ---- system and basic checks ------------------------------------------
    if isinstance(sys, control.TransferFunction):
        ss_in = control.ss(sys)
    elif isinstance(sys, control.StateSpace):
        ss_in = sys
    else:
        raise ValueError(
            f"sys must be a control.StateSpace or control.TransferFunction, got {type(sys).__name__}"
        )
    for name in ("A", "B", "C", "D"):
        _check_finite(name, np.asarray(getattr(ss_in, name), dtype=float))
    if not control.isctime(ss_in):
        raise ValueError(f"sys must be continuous-time (dt = 0), got dt={ss_in.dt}")
    A = np.array(ss_in.A, dtype=float)
    B = np.array(ss_in.B, dtype=float)
    C = np.array(ss_in.C, dtype=float)
    D = np.array(ss_in.D, dtype=float)
    n = A.shape[0]
    p, m = D.shape

    if marginal not in _MARGINAL_MODES:
        raise ValueError(f"marginal must be one of {_MARGINAL_MODES}, got {marginal!r}")
    if beta is not None:
        if (
            not isinstance(beta, numbers.Real)
            or isinstance(beta, bool)
            or not np.isfinite(beta)
            or beta < 0
        ):
            raise ValueError(f"beta must be a finite real number >= 0 (or None), got {beta!r}")
        beta = float(beta)
    if (beta is None or beta == 0.0) and p != m:
        raise ValueError(
            f"sys must be square (as many outputs as inputs) for relative-error BST "
            f"(beta=0 or None); got {p} outputs x {m} inputs. Pass beta > 0 to reduce "
            "[G, beta*I] (SLICOT AB09HD BETA), which accepts any shape"
        )
    if n < 2:
        raise ValueError(f"sys must have at least 2 states to be reduced, got n={n}")
    if not isinstance(order, numbers.Integral) or isinstance(order, bool):
        raise ValueError(
            f"order must be an integer in [1, {n - 1}] (n = {n} states), got {order!r}"
        )
    order = int(order)
    if not 1 <= order <= n - 1:
        raise ValueError(f"order must be an integer in [1, {n - 1}] (n = {n} states), got {order}")

    eig_scale = max(1.0, float(np.max(np.abs(np.linalg.eigvals(A)))))
    if alpha is None:
        alpha = -DEFAULT_ALPHA_REL * eig_scale
    else:
        if (
            not isinstance(alpha, numbers.Real)
            or isinstance(alpha, bool)
            or not np.isfinite(alpha)
            or alpha > 0
        ):
            raise ValueError(f"alpha must be a finite real number <= 0 (or None), got {alpha!r}")
        alpha = float(alpha)

    # ---- precondition: diagonal scaling of A (a similarity, BST-invariant) --
    _, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
    A = (A / scale[:, None]) * scale[None, :]
    B = B / scale[:, None]
    C = C * scale[None, :]

    # ---- alpha-stable / unstable decomposition ------------------------------
    A1, B1, C1, A2, B2, C2 = _stable_unstable_split(A, B, C, alpha)
    ns = A1.shape[0]
    nu = n - ns
    if ns == 0:
        raise ValueError(
            f"sys has no poles with real part < alpha={alpha:g} (all {n} poles are unstable or "
            "marginal), so there is no stable part to split off and reduce; choose alpha "
            "(<= 0) below some poles"
        )
    if order < nu:
        raise ValueError(
            f"order must be an integer in [{max(1, nu)}, {n - 1}]: sys has {nu} poles with real "
            f"part >= alpha={alpha:g} that are kept unreduced; got order={order}"
        )
    r = order - nu  # states of the reduced stable part

    # ---- the part to be reduced: G1 (split) or Gb = G * pi (factor) ----------
    if marginal == "factor" and nu > 0:
        if p != 1 or m != 1:
            raise ValueError(
                f"marginal='factor' needs a SISO system, got {p} outputs x {m} inputs; "
                "use marginal='split'"
            )
        # pi(s): monic polynomial of the kept poles.
        pi = np.real(np.poly(np.linalg.eigvals(A2)))
        mscale = max(np.linalg.norm(C, 2) * np.linalg.norm(B, 2), np.finfo(float).tiny)
        mk = [D] + [C @ np.linalg.matrix_power(A, j) @ B for j in range(nu)]
        # Relative degree >= nu  <=>  D = CB = ... = C A^{nu-2} B = 0 (Markov
        # parameter j compared with |C| |B| max|eig(A)|^(j-1)).
        for j in range(nu):
            if float(np.abs(mk[j]).max()) > 1e-10 * mscale * eig_scale ** (j - 1):
                name = "D" if j == 0 else f"C A^{j - 1} B"
                raise ValueError(
                    f"marginal='factor' needs relative degree >= {nu} (the number of poles with "
                    f"real part >= alpha={alpha:g}) so that G*pi(s) is proper; Markov parameter "
                    f"{name} is not zero. Use marginal='split'"
                )
        Ar_src, Br_src = A1, B1
        Cr_src = C1 @ _poly_matrix(pi, A1)
        Dr_src = mk[nu]
    else:
        Ar_src, Br_src, Cr_src, Dr_src = A1, B1, C1, D
        pi = None

    # ---- regularisation ------------------------------------------------------
    sv = np.linalg.svd(Dr_src, compute_uv=False)
    gain = max(_peak_gain(Ar_src, Br_src, Cr_src, Dr_src), np.finfo(float).tiny)
    if beta is None:
        if p == m and sv.size and sv.min() > np.sqrt(np.finfo(float).eps) * max(gain, sv.max()):
            betas = [0.0]
        else:
            betas = [rel * gain for rel in _AUTO_BETA_REL]
    else:
        if beta == 0.0 and (sv.max() == 0.0 or sv.min() <= np.sqrt(np.finfo(float).eps) * sv.max()):
            what = "D of the part being reduced" if pi is not None else "D"
            raise ValueError(
                f"beta=0 (pure relative-error BST) needs a nonsingular {what}; it is singular "
                f"(singular values {sv}); sys is strictly proper or rank deficient. Pass beta > 0 "
                "(or beta=None for the default), or marginal='factor' for a SISO system whose "
                "relative degree equals the number of kept poles"
            )
        betas = [beta]

    # ---- BST of the stable part ------------------------------------------------
    # BST is invariant under output scaling G -> G/g (with beta -> beta/g): P
    # and Q, hence the projections, do not change.  Scaling by
    # g = ||[D, beta*I]|| (so that ||Phi|| = 1) keeps the Riccati equation well
    # scaled for systems with tiny or huge gain.
    for k, beta in enumerate(betas):
        try:
            g = float(np.sqrt(np.linalg.norm(Dr_src @ Dr_src.T, 2) + beta**2))
            hsv, Lc, Lo, U, Vt = _bst_stable(Ar_src, Br_src, Cr_src / g, Dr_src / g, beta / g)
            break
        except ValueError:
            if k == len(betas) - 1:
                raise
    hsv_c = np.clip(hsv, 0.0, 1.0)
    n_unit = int(np.sum(hsv_c >= 1.0 - UNIT_HSV_TOL))
    if r < n_unit:
        raise ValueError(
            f"order={order} too small: the reduced part has {n_unit} phase-matrix Hankel singular "
            "value(s) equal to 1 (right-half-plane zeros, which BST must keep), so order must be an "
            f"integer in [{max(1, nu + n_unit)}, {n - 1}]"
        )
    tiny = MIN_HSV_REL * max(hsv_c[0], np.finfo(float).tiny)
    if r > 0 and hsv_c[r - 1] <= tiny:
        nmin = int(np.sum(hsv_c > tiny))
        raise ValueError(
            f"order={order} exceeds the minimal order: the reduced part has only {nmin} nonzero "
            f"phase-matrix Hankel singular values, so order must be an integer in "
            f"[{max(1, nu + n_unit)}, {nu + nmin}]"
        )
    trunc = hsv_c[r:]
    error_bound = float(np.prod((1.0 + trunc) / (1.0 - trunc)) - 1.0) if trunc.size else 0.0

    if r > 0:
        si = 1.0 / np.sqrt(hsv[:r])
        Tr = (Lc @ Vt[:r].T) * si[None, :]
        Tl = si[:, None] * (U[:, :r].T @ Lo.T)
        Ar, Br, Cr = Tl @ Ar_src @ Tr, Tl @ Br_src, Cr_src @ Tr
    else:
        Ar, Br, Cr = (
            np.zeros((0, 0)),
            np.zeros((0, Br_src.shape[1])),
            np.zeros((Cr_src.shape[0], 0)),
        )
    Dr = Dr_src

    # ---- put the kept part back --------------------------------------------------
    if nu == 0:
        Af, Bf, Cf, Df = Ar, Br, Cr, Dr
    elif pi is None:  # additive: Gr = G1r + G2
        Af = sla.block_diag(A2, Ar)
        Bf = np.vstack([B2, Br])
        Cf = np.hstack([C2, Cr])
        Df = Dr
    else:  # multiplicative (SISO): Gr = Gbr / pi, pi realised in companion form
        k = nu
        Ap = np.zeros((k, k))
        Ap[0, :] = -pi[1:]
        if k > 1:
            Ap[1:, :-1] = np.eye(k - 1)
        bp = np.zeros((k, 1))
        bp[0, 0] = 1.0
        cp = np.zeros((1, k))
        cp[0, -1] = 1.0
        # filter 1/pi fed by the output of Gbr: x_p' = Ap x_p + bp (Cr x_r + Dr u)
        Af = np.block([[Ap, bp @ Cr], [np.zeros((Ar.shape[0], k)), Ar]])
        Bf = np.vstack([bp @ Dr, Br])
        Cf = np.hstack([cp, np.zeros((1, Ar.shape[0]))])
        Df = np.zeros((1, 1))

    reduced = control.ss(
        Af,
        Bf,
        Cf,
        Df,
        inputs=list(ss_in.input_labels),
        outputs=list(ss_in.output_labels),
    )
    return StochasticTruncationResult(
        reduced=reduced,
        hankel_singular_values=hsv_c,
        error_bound=error_bound,
        order=order,
        n_unreduced=nu,
        alpha=alpha,
        beta=float(beta),
        marginal=marginal,
    )
