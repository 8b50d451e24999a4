"""The paper's eq. 1 and the controller's sine reading against the exact SMART kinematics.

Caballero et al. 2004, sec. 3, eq. 1 approximates the SMART transmission ratio by

    tr(q) = g / (q0 sqrt(1 - (q/q0)^2 f(q)^2)),   -q0 <= q <= q0,
    1 - |xi| <= f(q) <= 1 + |xi|,   (1 - |zeta|) k <= g(q) <= (1 + |zeta|) k,

with ``|xi|, |zeta| << 1``; with ``f = 1`` and ``g = k`` the joint angle is ``q = q0 sin(phi)``.
:func:`fit_eq1` fits eq. 1 to a :class:`~biped_zmp.model.smart.SmartLinkage`;
:func:`sin_approximation_error` measures the estimated model's reading
``q_i = a_i sin((gamma_i - gamma_ci)/236)`` (sec. 8).  Both are float-only analysis helpers;
:class:`~biped_zmp.model.smart.SmartLinkage` exposes them as methods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from biped_zmp.util.validation import check_number

__all__ = [
    "Eq1Fit",
    "SinApproximationError",
    "eq1_transmission_ratio",
    "fit_eq1",
    "sin_approximation_error",
]


@dataclass(frozen=True)
class Eq1Fit:
    """Least-squares fit of eq. 1 to the exact transmission ratio.

    With ``u = q / q0`` and ``s = (2/pi) asin(u)`` (the crank phase of the
    sin reading ``q = q0 sin(phi)``, scaled to [-1, 1]):

    * ``f(q) = 1 + xi(q)``, ``xi = (1 - u^2) sum_j xi_coefficients[j] u^j``,
      so that ``f(+-q0) = 1`` and eq. 1 is singular exactly at ``+-q0``;
    * ``g(q) = k (1 + zeta(q))``, ``zeta = sum_j zeta_coefficients[j]
      s^(j+1)``, so that ``g(0) = k``. ``zeta`` is a polynomial in ``s``
      rather than ``u`` because the coupler's asymmetry puts ``sqrt(1 +- u)``
      terms into the exact ``g``, which are smooth in ``s``.

    The split between ``f`` and ``g`` is not identifiable to first order (a
    ``(1 - u^2)``-shaped ``xi`` acts like a ``u^2`` term of ``zeta``); a small
    Tikhonov weight ``regularization`` on the coefficients picks the
    smallest-norm split.

    Attributes
    ----------
    q0_rad : float
        Half travel of the joint [rad] (the exact rocker half swing).
    k : float
        Gain [motor rad / rad of the sin phase]; ~ gear ratio.
    xi_coefficients, zeta_coefficients : tuple of float
        Polynomial coefficients as above.
    max_abs_xi, max_abs_zeta : float
        ``max |xi|`` and ``max |zeta|`` over the fitted range
        ``|q| <= fit_fraction q0`` (the polynomials are not meant for
        extrapolation to the toggles).
    max_relative_error, rms_relative_error : float
        ``|tr_eq1 / tr_exact - 1|`` over ``|q| <= fit_fraction q0``.
    fit_fraction : float
        Fraction of the half travel used for the fit and the error.
    regularization : float
        Tikhonov weight used.
    """

    q0_rad: float
    k: float
    xi_coefficients: tuple[float, ...]
    zeta_coefficients: tuple[float, ...]
    max_abs_xi: float
    max_abs_zeta: float
    max_relative_error: float
    rms_relative_error: float
    fit_fraction: float
    regularization: float


@dataclass(frozen=True)
class SinApproximationError:
    """Error of the controller's reading ``q ~ a sin((gamma - gamma_c)/N)``.

    Attributes
    ----------
    amplitude_rad : float
        ``a`` used [rad].
    max_abs_error_rad : float
        ``max |q_exact(gamma) - a sin((gamma - gamma_c)/N)|`` over the travel.
    max_relative_error : float
        ``max_abs_error_rad / q0``.
    gamma_at_max_rad : float
        Motor angle where the maximum occurs [motor rad].
    max_abs_velocity_ratio_error : float
        ``max |dq/dgamma - (a/N) cos((gamma - gamma_c)/N)|`` [rad / motor rad].
    max_relative_velocity_ratio_error : float
        ``max_abs_velocity_ratio_error / (a/N)``.
    """

    amplitude_rad: float
    max_abs_error_rad: float
    max_relative_error: float
    gamma_at_max_rad: float
    max_abs_velocity_ratio_error: float
    max_relative_velocity_ratio_error: float


def _xi_poly(u, xi):
    acc = 0.0 * u
    for cj in reversed(xi):
        acc = acc * u + cj
    return (1.0 - u * u) * acc


def _zeta_poly(u, zeta):
    s = (2.0 / np.pi) * np.arcsin(np.clip(u, -1.0, 1.0))
    acc = 0.0 * u
    for cj in reversed(zeta):
        acc = acc * s + cj
    return s * acc


def eq1_transmission_ratio(q, fit: Eq1Fit):
    """Eq. 1, ``tr(q) = g(q) / (q0 sqrt(1 - (q/q0)^2 f(q)^2))``.

    Parameters
    ----------
    q : float or array_like
        Joint angle [rad], ``|q| < q0``.
    fit : Eq1Fit
        Coefficients from :func:`fit_eq1`.

    Returns
    -------
    tr : float or ndarray
        Transmission ratio ``dgamma/dq`` [motor rad / rad].
    """
    u = np.asarray(q, dtype=float) / fit.q0_rad
    f = 1.0 + _xi_poly(u, fit.xi_coefficients)
    g = fit.k * (1.0 + _zeta_poly(u, fit.zeta_coefficients))
    with np.errstate(invalid="ignore", divide="ignore"):
        tr = g / (fit.q0_rad * np.sqrt(1.0 - (u * f) ** 2))
    return tr if np.ndim(tr) else float(tr)


def _travel_grid(linkage, n: int) -> np.ndarray:
    gamma_min, gamma_max = linkage.toggle_motor_angles
    return np.linspace(gamma_min, gamma_max, n)


def fit_eq1(
    linkage,
    fit_fraction: float = 0.95,
    n_xi: int = 3,
    n_zeta: int = 4,
    regularization: float = 1e-5,
    n_samples: int = 801,
) -> Eq1Fit:
    """Least-squares fit of eq. 1 to the exact ``tr(q)`` of ``linkage`` (a SmartLinkage).

    ``q0`` is the exact half travel (the ends of eq. 1's domain); ``k``, the ``n_xi``
    coefficients of ``xi`` and the ``n_zeta`` of ``zeta`` (see :class:`Eq1Fit`) minimise the
    mean squared log-ratio ``log(tr_eq1/tr_exact)`` over ``|q| <= fit_fraction q0`` (uniform in
    ``q``) plus ``regularization`` times the squared coefficients.
    """
    check_number("fit_fraction", fit_fraction, 0.0, 1.0, lo_open=True, hi_open=True)
    q0 = linkage.half_travel
    qs = np.linspace(-fit_fraction * q0, fit_fraction * q0, n_samples)
    # gamma(q): dense table + Newton polishing (q(gamma) is monotonic).
    gg = _travel_grid(linkage, 4001)
    qq = np.array([linkage.joint_angle(float(g)) for g in gg])
    gs = np.interp(qs, qq, gg)
    for _ in range(4):
        res = [linkage.joint_angle_derivatives(float(g)) for g in gs]
        gs = gs - (np.array([r[0] for r in res]) - qs) / np.array([r[1] for r in res])
    tr_exact = np.array([1.0 / linkage.velocity_ratio(float(g)) for g in gs])
    u = qs / q0
    sqrt_n = math.sqrt(n_samples)
    sqrt_lam = math.sqrt(regularization)

    def model(x):
        f = 1.0 + _xi_poly(u, x[1 : 1 + n_xi])
        g = x[0] * (1.0 + _zeta_poly(u, x[1 + n_xi :]))
        return g / (q0 * np.sqrt(1.0 - (u * f) ** 2))

    def residual(x):
        return np.r_[np.log(model(x) / tr_exact) / sqrt_n, sqrt_lam * x[1:]]

    centre = float(linkage.params.motor_angle_centre_rad)
    k0 = q0 * float(linkage.transmission_ratio(centre))
    x0 = np.r_[k0, np.zeros(n_xi + n_zeta)]
    x = least_squares(residual, x0, method="lm", xtol=1e-15, ftol=1e-15).x
    rel = model(x) / tr_exact - 1.0
    uu = np.linspace(-fit_fraction, fit_fraction, 2001)
    xi = tuple(float(v) for v in x[1 : 1 + n_xi])
    zeta = tuple(float(v) for v in x[1 + n_xi :])
    return Eq1Fit(
        q0_rad=q0,
        k=float(x[0]),
        xi_coefficients=xi,
        zeta_coefficients=zeta,
        max_abs_xi=float(np.max(np.abs(_xi_poly(uu, xi)))),
        max_abs_zeta=float(np.max(np.abs(_zeta_poly(uu, zeta)))),
        max_relative_error=float(np.max(np.abs(rel))),
        rms_relative_error=float(np.sqrt(np.mean(rel**2))),
        fit_fraction=float(fit_fraction),
        regularization=float(regularization),
    )


def sin_approximation_error(
    linkage, amplitude_rad: float | None = None, n_samples: int = 4001
) -> SinApproximationError:
    """Error of ``q ~ a sin((gamma - gamma_c)/N)`` over the travel of ``linkage``.

    Parameters
    ----------
    amplitude_rad : float, optional
        ``a`` [rad]; default the half travel ``q0``.
    """
    q0 = linkage.half_travel
    centre = float(linkage.params.motor_angle_centre_rad)
    gear_ratio = float(linkage.params.gear_ratio)
    a = q0 if amplitude_rad is None else float(amplitude_rad)
    gg = _travel_grid(linkage, n_samples)
    res = [linkage.joint_angle_derivatives(float(g)) for g in gg]
    q = np.array([r[0] for r in res])
    dq = np.array([r[1] for r in res])
    x = (gg - centre) / gear_ratio
    err = np.abs(q - a * np.sin(x))
    i = int(np.argmax(err))
    verr = np.abs(dq - a / gear_ratio * np.cos(x))
    return SinApproximationError(
        amplitude_rad=a,
        max_abs_error_rad=float(err[i]),
        max_relative_error=float(err[i] / q0),
        gamma_at_max_rad=float(gg[i]),
        max_abs_velocity_ratio_error=float(np.max(verr)),
        max_relative_velocity_ratio_error=float(np.max(verr) * gear_ratio / a),
    )
