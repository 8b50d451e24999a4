"""Robust stability of the ZMP loop: small-gain test and family-member loops (Caballero et al.
2004, sec. 7.2, eq. 10, Fig. 19).

Multiplicative uncertainty G = G_P (1 + W_G Delta), ||Delta||_inf <= 1: a controller that
stabilises G_P stabilises every such G if and only if ``||W_G T||_inf < 1``, T = L/(1 + L),
L = error_sign G_P C (the small-gain theorem). T does not depend on the Du/De scaling of
eq. 11, so the printed controllers are evaluated on G_Pe as printed or as (Du/De) C on G_P
with the same result. :func:`member_loop_analysis` gives, per identified family member, the
loop L_i = error_sign G_i C, its distance to -1 and the member-wise index
``max |(G_i/G_P - 1) T(jw)|``. :func:`loop_margins` and :func:`controller_comparison` set
"our" regulator beside the printed ones: cost of eq. 14, high-frequency gain, fastest pole,
gain and phase margins.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import control as ct
import numpy as np

from biped_zmp.design import chain, hinf
from biped_zmp.design.frd import frd_response
from biped_zmp.design.weights import MixedSensitivityWeights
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
    "loop_margins",
    "controller_comparison",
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
    rolloff="default",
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
    rolloff : ControlWeightRolloff or None or "default"
        W_u's roll-off, as :func:`~biped_zmp.design.chain.design_regulator` (default
        :data:`~biped_zmp.design.chain.ROLLOFF` on the paper's weights; None: eq. 12's
        constant W_u).

    Returns
    -------
    (dict, dict)
        ``{"ours_full": C, "ours_reduced": C_red}`` (unscaled, e = zmp - zmp_ref) and
        :meth:`~biped_zmp.design.chain.ReducedRegulatorDesign.summary` (gamma, peaks, orders,
        BST error bound, poles, high-frequency gain) with ``"comparison"``: the reduced
        regulator beside eqs. 15 and 16 (and beside ours with eq. 12's constant W_u when this
        one has a roll-off), from :func:`controller_comparison`.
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
            rolloff=rolloff,
        )
        regulators = {**paper_controllers(), "ours": design.reduced_unscaled}
        designs = {"ours": design}
        if design.rolloff is not None:
            designs["ours_constant_w_u"] = chain.design_reduced_regulator(reduced_order, None)
            regulators["ours_constant_w_u"] = designs["ours_constant_w_u"].reduced_unscaled
        comparison = controller_comparison(
            regulators, design_weights=design.full.weights, gammas=designs
        )
    info = design.summary()
    info["comparison"] = comparison
    return (
        {"ours_full": design.full_unscaled, "ours_reduced": design.reduced_unscaled},
        info,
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


def loop_margins(controller, plant=None, *, error_sign: int = pm.ERROR_SIGN) -> dict:
    """Gain and phase margins of L = error_sign G C (:func:`control.stability_margins`).

    Parameters
    ----------
    controller : LTI
        Unscaled controller, u = C e.
    plant : LTI, optional
        Unscaled plant; default eq. 9.

    Returns
    -------
    dict
        ``gain_margin`` [-] (the smallest loop-gain factor above 1 that destabilises),
        ``gain_margin_rad_s``, ``phase_margin_deg``, ``crossover_rad_s`` (|L| = 1),
        ``stability_margin`` (min |1 + L|), ``closed_loop_stable`` and
        ``fastest_closed_loop_pole_rad_s``.
    """
    require(error_sign in hinf.ERROR_CONVENTIONS, "error_sign", "-1 or +1", error_sign)
    g = ct.ss(pm.plant_gp() if plant is None else plant)
    c = ct.ss(controller)
    loop = g * c if error_sign > 0 else -(g * c)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm_deg, sm, w_gm, w_pm, _w_sm = ct.stability_margins(loop)
    poles = hinf._closed_loop_poles(g, c, hinf.ERROR_CONVENTIONS[error_sign])
    return {
        "gain_margin": float(gm),
        "gain_margin_rad_s": float(w_gm),
        "phase_margin_deg": float(pm_deg),
        "crossover_rad_s": float(w_pm),
        "stability_margin": float(sm),
        "closed_loop_stable": bool(np.all(poles.real < 0)),
        "fastest_closed_loop_pole_rad_s": float(np.max(np.abs(poles))),
    }


def controller_comparison(
    regulators: dict, *, plant=None, design_weights=None, gammas: dict | None = None
) -> dict:
    """Per regulator: cost of eq. 14 on G_Pe, high-frequency gain, poles and margins.

    Parameters
    ----------
    regulators : dict
        name -> unscaled regulator (``zmp_error`` -> ``trunk_motor_angle``), e.g.
        :func:`paper_controllers` and ``ReducedRegulatorDesign.reduced_unscaled``.
    plant : LTI, optional
        Unscaled plant the costs and margins are taken on; default eq. 9 (G_Pe = (Du/De) G_P).
    design_weights : MixedSensitivityWeights, optional
        A second set of weights to cost every regulator with (e.g. the roll-off weights).
    gammas : dict, optional
        name -> ReducedRegulatorDesign, whose gamma_opt and gamma are reported.

    Returns
    -------
    dict
        name -> {``cost_eq14`` (paper's weights), ``cost_design_weights`` (if given),
        ``high_frequency_gain`` (unscaled, :func:`~biped_zmp.design.hinf.high_frequency_gain`),
        ``high_frequency_gain_over_eq16`` (leading coefficients, same relative degree),
        ``gain_at_nyquist`` (|C(j pi/T)|, T = 0.9 ms, unscaled), ``fastest_pole_rad_s``,
        ``margins`` (:func:`loop_margins`), ``gamma_optimal``, ``gamma``}.
    """
    g = pm.plant_gp() if plant is None else plant
    g_scaled = ct.ss(pm.DU_OVER_DE * ct.ss(g))
    paper_weights = MixedSensitivityWeights.paper()
    eq16 = hinf.high_frequency_gain(chain.paper_regulator("eq16"))
    gammas = {} if gammas is None else gammas
    out = {}
    for name, regulator in regulators.items():
        c = ct.ss(regulator)
        scaled = c * (1.0 / pm.DU_OVER_DE)
        hf = hinf.high_frequency_gain(c)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cost = hinf.mixed_sensitivity_cost(g_scaled, scaled, paper_weights)
            design_cost = (
                None
                if design_weights is None
                else hinf.mixed_sensitivity_cost(g_scaled, scaled, design_weights)
            )
        ratio = (
            hf.leading_coefficient / eq16.leading_coefficient
            if hf.relative_degree == eq16.relative_degree
            else math.nan
        )
        design = gammas.get(name)
        out[name] = {
            "gamma_optimal": None if design is None else design.gamma_optimal,
            "gamma": None if design is None else design.gamma,
            "cost_eq14": float(cost.stacked.value),
            "peaks_eq14": [float(v) for v in cost.peaks],
            "cost_design_weights": None
            if design_cost is None
            else float(design_cost.stacked.value),
            "high_frequency_gain": hf.to_dict(),
            "high_frequency_gain_over_eq16": float(ratio),
            "gain_at_nyquist": float(
                abs(complex(np.asarray(c(1j * chain.NYQUIST_RAD_S)).ravel()[0]))
            ),
            "fastest_pole_rad_s": float(np.max(np.abs(c.poles()))) if c.nstates else 0.0,
            "margins": loop_margins(c, g),
        }
    return out
