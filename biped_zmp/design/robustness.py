"""Robust stability of the ZMP loop: small-gain test and family-member loops (section 7.2).

Multiplicative uncertainty G = G_P (1 + W_G Delta), ||Delta||_inf <= 1 (eq. 10): a controller
that stabilises G_P stabilises every such G if and only if

.. math:: \\| W_G T \\|_\\infty < 1, \\qquad T = L/(1 + L),\\; L = \\text{error\\_sign}\\, G_P C

(the small-gain theorem).  T does not depend on the Du/De scaling of eq. 11 (G_P C =
G_Pe C_e), so the printed controllers are evaluated either as printed on G_Pe or as
(Du/De) C on G_P, with the same result.  :func:`small_gain_test` reports the peak and its
frequency *as it comes out*, pass or fail; the norm is computed by
:func:`biped_zmp.design.hinf.hinf_norm_checked` (``system_norm`` on a balanced realization, and a
dense-grid peak beside it).

For the identified family members themselves (Fig. 19) :func:`member_loop_analysis` gives
each member's loop ``L_i = error_sign G_i C`` at the data frequencies, its distance to the
critical point ``min |1 + L_i|``, and the member-wise small-gain index
``max |(G_i/G_P - 1) T(jw)|`` on the grid (< 1 at every frequency means the member, seen as
a perturbation of G_P, cannot destabilise the loop at those frequencies).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import control as ct
import numpy as np

from biped_zmp.design import hinf
from biped_zmp.paper import equations as pm

__all__ = ["SmallGainResult", "small_gain_test", "small_gain_table", "paper_controllers",
           "our_controllers", "member_loop_analysis", "loop_response"]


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


def _unscaled(controller):
    return hinf.unscaled_controller(controller)


def small_gain_test(plant, controller, weight, *, error_sign: int = -1,
                    grid=hinf.DEFAULT_GRID_RAD_S, names=("controller", "plant", "W_G")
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
        -1: e = zmp - zmp_ref (the printed controllers).
    grid : array
        Frequencies [rad/s] for the grid peak.
    names : (str, str, str)
        Labels in the result.
    """
    conv = {-1: hinf.ZMP_MINUS_REF, 1: hinf.REF_MINUS_ZMP}.get(error_sign)
    if conv is None:
        raise ValueError(f"error_sign = {error_sign!r} is outside the allowed range: -1 or +1")
    poles = hinf._closed_loop_poles(plant, controller, conv)
    stable = bool(np.all(poles.real < 0))
    _, t, _ = hinf.closed_loop_maps(plant, controller, conv)
    if not stable:
        return SmallGainResult(*names, False, math.inf, math.nan, math.inf, False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chk = hinf.hinf_norm_checked(ct.ss(weight) * t, grid)
    return SmallGainResult(*names, True, float(chk.value), float(chk.peak_frequency_rad_s),
                           float(chk.grid_peak), bool(chk.value < 1.0))


def paper_controllers() -> dict:
    """Eqs. 15 (full, ninth order) and 16 (reduced, sixth order) for the unscaled plant G_P.

    (Du/De) C as in :func:`biped_zmp.design.hinf.unscaled_controller`; input ``zmp_error``
    (measured minus reference), output ``trunk_motor_angle`` [motor rad].
    """
    return {"eq15": _unscaled(pm.controller_eq15()), "eq16": _unscaled(pm.controller_eq16())}


def our_controllers(weights=None, *, gamma_factor: float = 1.01,
                    gamma_level: float | None = None, reduced_order: int = 6,
                    alpha: float = -0.1) -> tuple[dict, dict]:
    """Our mixed-sensitivity design (:func:`biped_zmp.design.hinf.synthesize`) and its BST reduction.

    Parameters
    ----------
    weights : hinf.MixedSensitivityWeights, optional
        Default: the paper's (eqs. 10, 12, 13).
    gamma_factor : float
        The central controller at ``gamma_factor * gamma_opt`` (1.01 moves the optimum's
        pole near -4e8 rad/s to about -117 rad/s; see :mod:`biped_zmp.design.hinf`).
    gamma_level : float, optional
        Skip the gamma search and use this level directly.
    reduced_order : int
        Order of the stochastic balanced truncation (:mod:`biped_zmp.design.reduction`), 6 as eq. 16.
    alpha : float
        BST stability boundary: the near-integrator (W_P's pole at -0.02) is kept.

    Returns
    -------
    (dict, dict)
        ``{"ours_full": C, "ours_reduced": C_red}`` (unscaled, e = zmp - zmp_ref) and design
        information (gamma, peaks, orders, BST error bound).
    """
    from biped_zmp.design.reduction import stochastic_balanced_truncation

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if gamma_level is None:
            opt = hinf.synthesize(weights=weights)
            design = hinf.synthesize(weights=weights, gamma_level=gamma_factor * opt.gamma)
            gamma_opt = opt.gamma
        else:
            design = hinf.synthesize(weights=weights, gamma_level=gamma_level)
            gamma_opt = None
        red = stochastic_balanced_truncation(design.controller, reduced_order, alpha=alpha)
        red_cost = hinf.mixed_sensitivity_cost(design.plant, red.reduced, design.weights)
    info = {"gamma_optimal": gamma_opt, "gamma": design.gamma,
            "full_order": design.order, "full_peaks": list(design.cost.peaks),
            "full_cost": design.cost.stacked.value,
            "reduced_order": red.order, "reduced_peaks": list(red_cost.peaks),
            "reduced_cost": red_cost.stacked.value, "reduced_stable": red_cost.stable,
            "bst_error_bound": red.error_bound,
            "full_poles": [[p.real, p.imag] for p in np.sort_complex(design.controller.poles())],
            "reduced_poles": [[p.real, p.imag] for p in np.sort_complex(red.reduced.poles())]}
    return {"ours_full": _unscaled(design.controller),
            "ours_reduced": _unscaled(red.reduced)}, info


def small_gain_table(plants: dict, controllers: dict, weights: dict, *,
                     error_sign: int = -1) -> list[SmallGainResult]:
    """:func:`small_gain_test` for every (plant, weight) pair in ``zip`` order x controller.

    ``plants`` and ``weights`` are dicts with the same keys (each weight is relative to its
    nominal); every controller is tested against each.
    """
    out = []
    for key, plant in plants.items():
        weight = weights[key]
        for cname, c in controllers.items():
            out.append(small_gain_test(plant, c, weight, error_sign=error_sign,
                                       names=(cname, key, key)))
    return out


def loop_response(response, controller, omega, *, error_sign: int = -1) -> np.ndarray:
    """``L(jw) = error_sign G(jw) C(jw)`` from samples of G at ``omega``."""
    c = np.asarray(ct.frequency_response(controller, omega).complex).reshape(-1)
    return error_sign * np.asarray(response, complex).reshape(-1) * c


def member_loop_analysis(families: dict, nominal, controller, *, error_sign: int = -1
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
    from biped_zmp.sysid.identification import frd_response

    out = {}
    for name, frd in families.items():
        omega, g = frd_response(frd)
        L = loop_response(g, controller, omega, error_sign=error_sign)
        gp = np.asarray(ct.frequency_response(nominal, omega).complex).reshape(-1)
        Lp = loop_response(gp, controller, omega, error_sign=error_sign)
        T = Lp / (1 + Lp)
        idx = np.abs((g / gp - 1) * T)
        dist = np.abs(1 + L)
        out[name] = {"omega": omega, "L": L,
                     "min_distance_to_minus_one": float(dist.min()),
                     "at_rad_s": float(omega[np.argmin(dist)]),
                     "small_gain_index": float(idx.max()),
                     "index_at_rad_s": float(omega[np.argmax(idx)])}
    return out
