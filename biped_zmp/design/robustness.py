"""Robust stability of the ZMP loop: small-gain test and family-member loops (Caballero et al.
2004, sec. 7.2, eq. 10, Fig. 19).

Multiplicative uncertainty G = G_P (1 + W_G Delta), ||Delta||_inf <= 1: a controller that
stabilises G_P stabilises every such G if and only if ``||W_G T||_inf < 1``, T = L/(1 + L),
L = error_sign G_P C (the small-gain theorem). T does not depend on the Du/De scaling of
eq. 11, so the printed controllers are evaluated on G_Pe as printed or as (Du/De) C on G_P
with the same result. :func:`member_loop_analysis` gives, per identified family member, the
loop L_i = error_sign G_i C, its distance to -1 and the member-wise index
``max |(G_i/G_P - 1) T(jw)|``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import control as ct
import numpy as np

from biped_zmp.design import chain, hinf
from biped_zmp.design.frd import frd_response
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import require

__all__ = [
    "SmallGainResult",
    "small_gain_test",
    "small_gain_table",
    "paper_controllers",
    "our_controllers",
    "member_loop_analysis",
    "loop_response",
]


@dataclass(frozen=True)
class SmallGainResult:
    """Outcome of the small-gain test ||W_G T||_inf < 1 for one plant/controller/weight."""

    controller: str
    plant: str
    weight: str
    nominal_stable: bool
    peak: float  # ||W_G T||_inf (system_norm on a balanced realization); inf if unstable
    peak_frequency_rad_s: float  # where the grid peak is
    grid_peak: float
    passes: bool  # nominal_stable and peak < 1

    def to_dict(self) -> dict:
        return asdict(self)


def small_gain_test(
    plant,
    controller,
    weight,
    *,
    error_sign: int = pm.ERROR_SIGN,
    grid=hinf.DEFAULT_GRID_RAD_S,
    names=("controller", "plant", "W_G"),
) -> SmallGainResult:
    """The small-gain robust-stability test ``||W_G T||_inf < 1``.

    Parameters
    ----------
    plant : LTI
        Nominal G_P (unscaled: ``trunk_motor_angle`` -> ``zmp``), e.g. eq. 9.
    controller : LTI
        u = C e on the same (unscaled) plant; for the printed eqs. 15/16 use
        :func:`paper_controllers` (which multiplies by Du/De).
    weight : LTI
        W_G (eq. 10 or a cover from :mod:`biped_zmp.design.uncertainty`).
    error_sign : {-1, +1}
        e = error_sign (zmp_ref - zmp); default the printed controllers' -1
        (:data:`biped_zmp.paper.equations.ERROR_SIGN`, e = zmp - zmp_ref).
    grid : array
        Frequencies [rad/s] for the grid peak.
    names : (str, str, str)
        Labels in the result.
    """
    require(error_sign in hinf.ERROR_CONVENTIONS, "error_sign", "-1 or +1", error_sign)
    conv = hinf.ERROR_CONVENTIONS[error_sign]
    poles = hinf._closed_loop_poles(plant, controller, conv)
    stable = bool(np.all(poles.real < 0))
    _, t, _ = hinf.closed_loop_maps(plant, controller, conv)
    if not stable:
        return SmallGainResult(*names, False, math.inf, math.nan, math.inf, False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chk = hinf.hinf_norm_checked(ct.ss(weight) * t, grid)
    return SmallGainResult(
        *names,
        True,
        float(chk.value),
        float(chk.peak_frequency_rad_s),
        float(chk.grid_peak),
        bool(chk.value < 1.0),
    )


def paper_controllers() -> dict:
    """Eqs. 15 (full, ninth order) and 16 (reduced, sixth order) for the unscaled plant G_P.

    (Du/De) C as in :func:`biped_zmp.design.hinf.unscaled_controller`; input ``zmp_error``
    (measured minus reference), output ``trunk_motor_angle`` [motor rad].
    """
    return {"eq15": chain.paper_regulator("eq15"), "eq16": chain.paper_regulator("eq16")}


def our_controllers(
    weights=None,
    *,
    gamma_factor: float = chain.GAMMA_MARGIN,
    gamma_level: float | None = None,
    reduced_order: int = chain.REDUCED_ORDER,
    alpha: float = chain.KEEP_POLES_ABOVE,
    marginal: str = chain.REDUCTION_MARGINAL,
) -> tuple[dict, dict]:
    """Our mixed-sensitivity design and its BST reduction, from
    :func:`biped_zmp.design.chain.design_regulator` (the controller the cascade runs).

    Parameters
    ----------
    weights : hinf.MixedSensitivityWeights, optional
        Default: the paper's (eqs. 10, 12, 13).
    gamma_factor : float
        The central controller at ``gamma_factor * gamma_opt``.
    gamma_level : float, optional
        Skip the gamma search and use this level directly.
    reduced_order : int
        Order of the stochastic balanced truncation, 6 as eq. 16.
    alpha : float
        BST stability boundary: the near-integrator (W_P's pole at -0.02) is kept.
    marginal : {"factor", "split"}
        How the kept pole is handled by the BST.

    Returns
    -------
    (dict, dict)
        ``{"ours_full": C, "ours_reduced": C_red}`` (unscaled, e = zmp - zmp_ref) and
        :meth:`~biped_zmp.design.chain.ReducedRegulatorDesign.summary` (gamma, peaks, orders,
        BST error bound, poles).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        design = chain.design_regulator(
            weights=weights,
            gamma_margin=gamma_factor,
            gamma_level=gamma_level,
            order=reduced_order,
            keep_poles_above=alpha,
            marginal=marginal,
        )
    return (
        {"ours_full": design.full_unscaled, "ours_reduced": design.reduced_unscaled},
        design.summary(),
    )


def small_gain_table(
    plants: dict, controllers: dict, weights: dict, *, error_sign: int = pm.ERROR_SIGN
) -> list[SmallGainResult]:
    """:func:`small_gain_test` for every (plant, weight) pair in ``zip`` order x controller.

    ``plants`` and ``weights`` are dicts with the same keys (each weight is relative to its
    nominal); every controller is tested against each.
    """
    out = []
    for key, plant in plants.items():
        weight = weights[key]
        for cname, c in controllers.items():
            out.append(
                small_gain_test(plant, c, weight, error_sign=error_sign, names=(cname, key, key))
            )
    return out


def loop_response(response, controller, omega, *, error_sign: int = pm.ERROR_SIGN) -> np.ndarray:
    """``L(jw) = error_sign G(jw) C(jw)`` from samples of G at ``omega``."""
    c = np.asarray(ct.frequency_response(controller, omega).complex).reshape(-1)
    return error_sign * np.asarray(response, complex).reshape(-1) * c


def member_loop_analysis(
    families: dict, nominal, controller, *, error_sign: int = pm.ERROR_SIGN
) -> dict:
    """Per family member: loop samples, distance to -1 and member-wise small-gain index.

    Parameters
    ----------
    families : dict
        name -> SISO FRD (e.g. :attr:`IdentificationResult.families`).
    nominal : LTI
        G_P the members are compared with (for the T of the index).
    controller : LTI
        Unscaled controller.

    Returns
    -------
    dict
        name -> {"omega", "L", "min_distance_to_minus_one", "at_rad_s",
        "small_gain_index", "index_at_rad_s"}.
    """
    out = {}
    for name, frd in families.items():
        omega, g = frd_response(frd)
        L = loop_response(g, controller, omega, error_sign=error_sign)
        gp = np.asarray(ct.frequency_response(nominal, omega).complex).reshape(-1)
        Lp = loop_response(gp, controller, omega, error_sign=error_sign)
        T = Lp / (1 + Lp)
        idx = np.abs((g / gp - 1) * T)
        dist = np.abs(1 + L)
        out[name] = {
            "omega": omega,
            "L": L,
            "min_distance_to_minus_one": float(dist.min()),
            "at_rad_s": float(omega[np.argmin(dist)]),
            "small_gain_index": float(idx.max()),
            "index_at_rad_s": float(omega[np.argmax(idx)]),
        }
    return out
