"""Multiplicative uncertainty cover of identified families, in the spirit of MATLAB ``ucover``
(Caballero et al. 2004, sec. 7.1, eq. 10, Fig. 15).

:func:`uncertainty_cover` fits a stable, minimum-phase W_G with
``|W_G(jw)| >= max_i |G_Ai(jw)/G_P(jw) - 1|`` at every frequency of the data (slycot
``sb10yd``, raised until it bounds every point); the plant set G_P (1 + W_G Delta) then
contains every member. Inconsistent input raises :class:`CoverInputError`. The method and
its checks: ``docs/identification.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control as ct
import numpy as np
import slycot

from biped_zmp.paper import equations as pm

__all__ = [
    "CoverInputError",
    "relative_deviations",
    "fit_magnitude_weight",
    "UncertaintyCover",
    "uncertainty_cover",
    "bound_ratio",
]


class CoverInputError(ValueError):
    """The data given to the cover are inconsistent (the message says how)."""


def _member_data(member):
    if isinstance(member, ct.FrequencyResponseData):
        omega = np.asarray(member.omega, float).reshape(-1)
        resp = np.asarray(member.frdata if hasattr(member, "frdata") else member.fresp, complex)
        if resp.ndim == 3 and resp.shape[:2] != (1, 1):
            raise CoverInputError(
                f"family member {member.name!r} is not SISO ({resp.shape[0]}x{resp.shape[1]})"
            )
        return omega, resp.reshape(-1)
    if isinstance(member, (tuple, list)) and len(member) == 2:
        omega = np.asarray(member[0], float).reshape(-1)
        resp = np.asarray(member[1], complex).reshape(-1)
        if omega.shape != resp.shape:
            raise CoverInputError(
                f"family member has {omega.size} frequencies and {resp.size} responses"
            )
        return omega, resp
    raise CoverInputError(
        "a family member must be a SISO control.FrequencyResponseData or "
        f"an (omega, response) pair, got {type(member).__name__}"
    )


def _evaluate(nominal, omega) -> np.ndarray:
    if isinstance(nominal, ct.FrequencyResponseData):
        w, r = _member_data(nominal)
        if w.shape != omega.shape or not np.allclose(w, omega, rtol=1e-9, atol=0):
            raise CoverInputError(
                "the nominal FRD is on a different frequency grid than the family"
            )
        return r
    if isinstance(nominal, (ct.TransferFunction, ct.StateSpace)):
        if nominal.ninputs != 1 or nominal.noutputs != 1:
            raise CoverInputError("the nominal model must be SISO")
        return np.asarray(ct.frequency_response(nominal, omega).complex).reshape(-1)
    raise CoverInputError(
        f"the nominal must be an LTI system or an FRD, got {type(nominal).__name__}"
    )


def relative_deviations(families, nominal) -> tuple[np.ndarray, np.ndarray]:
    """``|G_i(jw)/G_P(jw) - 1|`` for every member, on the common grid.

    Parameters
    ----------
    families : dict or sequence
        Members: SISO FRDs or ``(omega, response)`` pairs, all on the same grid.
    nominal : LTI or FRD
        G_P (e.g. eq. 9, :func:`biped_zmp.paper.equations.plant_gp`, or an identified nominal).

    Returns
    -------
    (omega, deviations)
        ``deviations`` has shape (n_members, n_frequencies).

    Raises
    ------
    CoverInputError
        Empty family, mismatched grids, non-finite data or frequencies, a nominal that
        vanishes on the grid.
    """
    members = list(families.values()) if isinstance(families, dict) else list(families or [])
    if not members:
        raise CoverInputError("uncertainty cover: the family is empty (no frequency responses)")
    data = [_member_data(m) for m in members]
    omega = data[0][0]
    if omega.size == 0:
        raise CoverInputError("uncertainty cover: a family member has no frequency points")
    for k, (w, r) in enumerate(data):
        if w.shape != omega.shape or not np.allclose(w, omega, rtol=1e-9, atol=0):
            raise CoverInputError(
                f"uncertainty cover: member {k} is on a different frequency "
                f"grid ({w.size} points, [{w.min():.4g}, {w.max():.4g}] rad/s) "
                f"than member 0 ({omega.size} points, "
                f"[{omega.min():.4g}, {omega.max():.4g}] rad/s)"
            )
        if not np.all(np.isfinite(r)):
            bad = omega[~np.isfinite(r)]
            raise CoverInputError(
                f"uncertainty cover: member {k} has non-finite responses "
                f"(NaN/inf) at w = {np.round(bad, 4).tolist()} rad/s"
            )
    if not np.all(np.isfinite(omega)) or np.any(omega <= 0) or np.any(np.diff(omega) <= 0):
        raise CoverInputError(
            "uncertainty cover: frequencies must be finite, > 0 and strictly increasing"
        )
    g_nom = _evaluate(nominal, omega)
    if not np.all(np.isfinite(g_nom)) or np.any(np.abs(g_nom) == 0):
        raise CoverInputError("uncertainty cover: the nominal is zero or non-finite on the grid")
    dev = np.array([np.abs(r / g_nom - 1.0) for _, r in data])
    return omega, dev


def bound_ratio(weight, omega, bound) -> np.ndarray:
    """``|W(jw_k)| / bound_k`` (>= 1 everywhere means W covers the data)."""
    mag = np.abs(np.asarray(ct.frequency_response(weight, omega).complex).reshape(-1))
    return mag / np.asarray(bound, float)


def _sb10yd_fit(omega, magnitude, order):
    out = slycot.sb10yd(
        0,
        1,
        omega.size,
        np.asarray(magnitude, float),
        np.zeros(omega.size),
        np.asarray(omega, float),
        int(order),
        0.0,
    )
    n, A, B, C, D = out
    sys = ct.ss(
        np.asarray(A, float).reshape(n, n),
        np.asarray(B, float).reshape(n, 1),
        np.asarray(C, float).reshape(1, n),
        np.asarray(D, float).reshape(1, 1),
    )
    return sys


def fit_magnitude_weight(
    omega, bound, order: int = 4, *, max_iterations: int = 30, floor_relative: float = 1e-3
):
    """Stable, minimum-phase W of ``order`` with ``|W(jw_k)| >= bound_k`` on the grid.

    Parameters
    ----------
    omega : array
        Frequencies [rad/s], > 0, increasing.
    bound : array
        Non-negative magnitudes to cover.
    order : int
        McMillan degree of W (4, as eq. 10).
    max_iterations : int
        Refits raising the target where W falls short (``docs/identification.md``).
    floor_relative : float
        Zero or tiny data are raised to ``floor_relative * max(bound)`` (SB10YD needs a
        non-vanishing target).

    Returns
    -------
    (control.TransferFunction, dict)
        The weight and diagnostics (iterations, final scale factor, min ratio).
    """
    omega = np.asarray(omega, float).reshape(-1)
    bound = np.asarray(bound, float).reshape(-1)
    if omega.shape != bound.shape or omega.size == 0:
        raise CoverInputError(
            f"fit_magnitude_weight: {omega.size} frequencies and {bound.size} bounds"
        )
    if not (np.all(np.isfinite(omega)) and np.all(np.isfinite(bound))):
        raise CoverInputError("fit_magnitude_weight: NaN or inf in the data")
    if np.any(omega <= 0) or np.any(np.diff(omega) <= 0):
        raise CoverInputError("fit_magnitude_weight: frequencies must be > 0, increasing")
    if np.any(bound < 0) or not np.any(bound > 0):
        raise CoverInputError("fit_magnitude_weight: bounds must be >= 0 and not all zero")
    if not (isinstance(order, (int, np.integer)) and 1 <= order <= omega.size - 1):
        raise CoverInputError(
            f"fit_magnitude_weight: order = {order!r} must be an integer in "
            f"[1, {omega.size - 1}] (number of frequencies - 1)"
        )
    target_min = floor_relative * bound.max()
    data = np.maximum(bound, target_min)
    target = data.copy()
    best = None
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 (the count goes into info)
        sys = _sb10yd_fit(omega, target, order)
        ratio = bound_ratio(sys, omega, data)
        if not np.all(np.isfinite(ratio)):
            break
        scale = max(1.0, float(np.max(1.0 / ratio)))
        # Keep the fit that needs the smallest final scale (least conservative).
        if best is None or scale < best[1]:
            best = (sys, scale)
        if scale <= 1.0 + 1e-12:
            break
        target = target * np.maximum(1.0 / ratio, 1.0)
    if best is None:
        raise RuntimeError("fit_magnitude_weight: sb10yd returned a non-finite fit")
    sys, scale = best
    sys = sys * (scale * (1.0 + 1e-9))
    w = ct.tf(sys)
    w = ct.tf(w.num[0][0], w.den[0][0], inputs="zmp_scaled", outputs="z_w_g", name="W_G_cover")
    poles = np.atleast_1d(w.poles())
    zeros = np.atleast_1d(w.zeros())
    ratio = bound_ratio(w, omega, data)
    info = {
        "iterations": iterations,
        "final_scale": float(scale),
        "min_ratio": float(ratio.min()),
        "stable": bool(np.all(poles.real < 0)),
        "minimum_phase": bool(np.all(zeros.real < 0)),
        "order": int(len(poles)),
    }
    if not (info["stable"] and info["minimum_phase"]):
        raise RuntimeError(
            f"fit_magnitude_weight: fit is not stable and minimum phase "
            f"(poles {poles}, zeros {zeros})"
        )
    if info["min_ratio"] < 1.0:
        raise RuntimeError(
            f"fit_magnitude_weight: bound violated (min ratio {info['min_ratio']:.6g})"
        )
    return w, info


@dataclass
class UncertaintyCover:
    """Result of :func:`uncertainty_cover`.

    Attributes
    ----------
    weight : control.TransferFunction
        W_G: stable, minimum phase, ``|W_G(jw_k)| >= bound_k``.
    omega : ndarray
        Data grid [rad/s].
    deviations : ndarray (n_members, n_frequencies)
        ``|G_i/G_P - 1|``.
    bound : ndarray
        Their maximum over the members (the envelope that is covered).
    info : dict
        Fit diagnostics (:func:`fit_magnitude_weight`).
    """

    weight: ct.TransferFunction
    omega: np.ndarray
    deviations: np.ndarray
    bound: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def weight_magnitude(self) -> np.ndarray:
        return np.abs(np.asarray(ct.frequency_response(self.weight, self.omega).complex)).reshape(
            -1
        )

    def covers(self) -> bool:
        """True if |W_G| >= the envelope at every grid frequency."""
        return bool(np.all(self.weight_magnitude >= self.bound))

    def compare(self, other=None) -> dict:
        """Compare with another weight (default eq. 10) on the grid and on the data."""
        other = pm.uncertainty_weight_wg() if other is None else other
        mo = np.abs(np.asarray(ct.frequency_response(other, self.omega).complex)).reshape(-1)
        mw = self.weight_magnitude
        return {
            "other_bounds_data": bool(np.all(mo >= self.bound)),
            "other_min_ratio_to_data": float(np.min(mo / self.bound)),
            "other_min_ratio_frequency_rad_s": float(self.omega[np.argmin(mo / self.bound)]),
            "cover_min_ratio_to_data": float(np.min(mw / self.bound)),
            "ratio_cover_to_other_dB": (20 * np.log10(mw / mo)).tolist(),
            "cover_dc_gain": float(abs(np.squeeze(ct.evalfr(self.weight, 0)))),
            "other_dc_gain": float(abs(np.squeeze(ct.evalfr(other, 0)))),
            "cover_hf_gain": float(abs(self.weight.num[0][0][0] / self.weight.den[0][0][0])),
            "other_hf_gain": float(
                abs(np.asarray(other.num[0][0])[0] / np.asarray(other.den[0][0])[0])
            ),
        }


def uncertainty_cover(families, nominal=None, order: int = 4, **fit_options) -> UncertaintyCover:
    """W_G covering ``max_i |G_i/G_P - 1|`` (eq. 10's construction, Fig. 15).

    Parameters
    ----------
    families : dict or sequence
        Identified members (FRDs or (omega, response) pairs) on one grid.
    nominal : LTI or FRD, optional
        G_P; default eq. 9.
    order : int
        Order of W_G (default 4, as eq. 10).
    **fit_options
        Passed to :func:`fit_magnitude_weight`.
    """
    nominal = pm.plant_gp() if nominal is None else nominal
    omega, dev = relative_deviations(families, nominal)
    bound = dev.max(axis=0)
    weight, info = fit_magnitude_weight(omega, bound, order, **fit_options)
    return UncertaintyCover(weight=weight, omega=omega, deviations=dev, bound=bound, info=info)
