"""The complex response at the excitation frequency of one sine-sweep point (Caballero et al.
2004, sec. 7.1): a least-squares fit of the fundamental over whole periods, with the fraction
of the signal's power it explains (:func:`extract_harmonic`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["HarmonicFit", "extract_harmonic"]


# ------------------------------------------------------------------------ extractor
@dataclass(frozen=True)
class HarmonicFit:
    """Fundamental of a periodic signal, from :func:`extract_harmonic`.

    ``phasor`` is Y in ``y(t) ~ offset + Im(Y exp(j w t)) + harmonics``, i.e. the complex
    amplitude relative to ``sin(w t)``: a signal ``a sin(w t + phi)`` has ``Y = a exp(j phi)``.
    """

    frequency_rad_s: float
    phasor: complex
    offset: float
    harmonics: tuple  # phasors of harmonics 2..n
    residual_rms: float  # rms of y minus the full harmonic fit
    ac_rms: float  # rms of y minus its offset
    fundamental_fraction: float  # |Y|^2/2 / ac_rms^2, in [0, 1]
    n_periods: int
    n_samples: int

    @property
    def residual_fraction(self) -> float:
        """residual_rms / ac_rms (0 for a noise-free periodic signal)."""
        return self.residual_rms / self.ac_rms if self.ac_rms > 0 else 0.0


def extract_harmonic(
    t,
    y,
    frequency_rad_s: float,
    *,
    t_start: float,
    n_periods: int | None = None,
    n_harmonics: int = 5,
) -> HarmonicFit:
    """Least-squares fit of ``offset + sum_k (b_k sin k w t + c_k cos k w t)`` to ``y``.

    Parameters
    ----------
    t, y : array
        Samples (time in s); only ``t_start <= t <= t_start + n_periods * 2 pi / w`` is used.
    frequency_rad_s : float
        Excitation frequency w [rad/s].
    t_start : float
        Start of the analysis window [s] (after the transient).
    n_periods : int, optional
        Whole periods analysed; default all that fit in the samples after ``t_start``.
    n_harmonics : int
        Harmonics fitted (1 = fundamental only).

    Returns
    -------
    HarmonicFit

    Raises
    ------
    ValueError
        Non-finite samples, no complete period, or fewer samples than unknowns.
    """
    t = np.asarray(t, float).reshape(-1)
    y = np.asarray(y, float).reshape(-1)
    w = float(frequency_rad_s)
    if t.shape != y.shape:
        raise ValueError(f"extract_harmonic: t and y differ in length ({t.size}, {y.size})")
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"extract_harmonic: frequency {w!r} must be finite and > 0")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise ValueError("extract_harmonic: samples must be finite")
    period = 2 * math.pi / w
    available = (t[-1] - t_start) / period if t.size else 0.0
    if n_periods is None:
        n_periods = int(math.floor(available + 1e-9))
    if n_periods < 1 or available + 1e-6 < n_periods:
        raise ValueError(
            f"extract_harmonic: {available:.3g} periods after t_start = {t_start} "
            f"s, {n_periods or 1} needed"
        )
    t_end = t_start + n_periods * period
    m = (t >= t_start - 1e-12) & (t <= t_end + 1e-9)
    # Drop the last sample if it closes the period exactly (keeps the sum uniform).
    tt, yy = t[m], y[m]
    if tt.size > 1 and abs(tt[-1] - t_end) < 1e-9 and abs(tt[0] - t_start) < 1e-9:
        tt, yy = tt[:-1], yy[:-1]
    cols = [np.ones_like(tt)]
    for k in range(1, n_harmonics + 1):
        cols += [np.sin(k * w * tt), np.cos(k * w * tt)]
    X = np.column_stack(cols)
    if tt.size < 2 * X.shape[1]:
        raise ValueError(f"extract_harmonic: {tt.size} samples for {X.shape[1]} unknowns")
    # Normal equations: over whole periods the basis is nearly orthogonal (Gram matrix close
    # to diag(n, n/2, ..., n/2), condition number about 2), so they lose nothing against an
    # SVD least-squares, which costs several times more through a multithreaded BLAS on a
    # loaded machine.  einsum keeps the products off the BLAS threads.
    gram = np.einsum("ki,kj->ij", X, X)
    coef = np.linalg.solve(gram, np.einsum("ki,k->i", X, yy))
    fit = X @ coef
    phasors = [complex(coef[2 * k - 1], coef[2 * k]) for k in range(1, n_harmonics + 1)]
    ac = yy - coef[0]
    ac_rms = float(np.sqrt(np.mean(ac**2)))
    residual_rms = float(np.sqrt(np.mean((yy - fit) ** 2)))
    frac = (abs(phasors[0]) ** 2 / 2) / ac_rms**2 if ac_rms > 0 else 0.0
    return HarmonicFit(
        frequency_rad_s=w,
        phasor=phasors[0],
        offset=float(coef[0]),
        harmonics=tuple(phasors[1:]),
        residual_rms=residual_rms,
        ac_rms=ac_rms,
        fundamental_fraction=float(min(frac, 1.0)),
        n_periods=int(n_periods),
        n_samples=int(tt.size),
    )
