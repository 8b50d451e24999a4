"""The outer-loop design chain (Caballero et al. 2004, sec. 7.2): mixed-sensitivity synthesis
(eq. 14), stochastic balanced truncation to sixth order (eq. 16), unscaling for the simulated
prototype.

:func:`design_regulator` is the one place that designs "our" controller: the cascade
(:func:`design_reduced_regulator`, :func:`design_end_regulator`) and the robustness analysis
(:func:`biped_zmp.design.robustness.our_controllers`) all call it. The paper's printed
eq. 15/16 is :func:`paper_regulator`. Why these defaults: ``docs/readings.md`` (gamma margin)
and ``docs/reduction.md`` (the kept near-integrator, ``marginal="factor"``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import control as ct
import numpy as np

from biped_zmp.design import hinf
from biped_zmp.design.reduction import StochasticTruncationResult, stochastic_balanced_truncation
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.paper import equations as paper_models
from biped_zmp.util.validation import check_int, check_number, fail

__all__ = [
    "GAMMA_MARGIN",
    "KEEP_POLES_ABOVE",
    "REDUCTION_MARGINAL",
    "REDUCED_ORDER",
    "ReducedRegulatorDesign",
    "design_regulator",
    "design_reduced_regulator",
    "paper_regulator",
    "smart_gain_ratio",
    "design_end_regulator",
]

#: Synthesise slightly above the optimal level: at gamma_opt the central controller has a pole
#: at about -4e8 rad/s (a flat ||W_u C S|| plateau), which a 0.9 ms discrete loop cannot carry;
#: at 1.01 gamma_opt its fastest poles are -970 +- 971j rad/s and the cost rises 1 %.
GAMMA_MARGIN = 1.01

#: BST stability boundary: W_P's pole at -0.02 (a near-integrator) lies above it and is kept
#: exactly; the rest is reduced.
KEEP_POLES_ABOVE = -0.1

#: The kept pole is factored out, C = C_b/(s + 0.02), and the biproper C_b reduced, as eq. 16
#: evidently was (it keeps the integrator as a factor): a relative-error bound for C itself.
REDUCTION_MARGINAL = "factor"

#: Order of the reduced controller, as eq. 16.
REDUCED_ORDER = 6


def _poles(sys) -> list:
    return [[p.real, p.imag] for p in np.sort_complex(sys.poles())]


@dataclass(frozen=True)
class ReducedRegulatorDesign:
    """A synthesized and reduced outer-loop regulator, scaled and unscaled."""

    full: hinf.HinfDesign  # ninth order, on the scaled plant G_Pe
    reduction: StochasticTruncationResult
    reduced_scaled: ct.StateSpace  # zmp_error_scaled -> trunk_motor_angle_scaled
    reduced_unscaled: ct.StateSpace  # zmp_error [normalised] -> trunk_motor_angle [motor rad]
    cost: hinf.ClosedLoopCost  # of the reduced controller on the design plant
    full_unscaled: ct.StateSpace  # the ninth-order controller, unscaled
    gamma_optimal: float | None  # mixsyn's optimum (None if a gamma level was given)

    @property
    def gamma(self) -> float:
        """The level the full controller was synthesized at."""
        return self.full.gamma

    @property
    def bst_error_bound(self) -> float:
        """A-priori BST bound of the reduction (see :func:`stochastic_balanced_truncation`)."""
        return self.reduction.error_bound

    def summary(self) -> dict:
        """Orders, gammas, peaks, costs, the BST bound and the poles, as plain numbers."""
        return {
            "gamma_optimal": self.gamma_optimal,
            "gamma": self.gamma,
            "full_order": self.full.order,
            "full_peaks": list(self.full.cost.peaks),
            "full_cost": self.full.cost.stacked.value,
            "reduced_order": self.reduction.order,
            "reduced_peaks": list(self.cost.peaks),
            "reduced_cost": self.cost.stacked.value,
            "reduced_stable": self.cost.stable,
            "bst_error_bound": self.bst_error_bound,
            "bst_marginal": self.reduction.marginal,
            "bst_alpha": self.reduction.alpha,
            "full_poles": _poles(self.full.controller),
            "reduced_poles": _poles(self.reduced_scaled),
        }


def _design(
    plant, weights, gamma_margin, gamma_level, order, keep_poles_above, marginal
) -> ReducedRegulatorDesign:
    if gamma_level is None:
        gamma_opt = hinf.synthesize(plant=plant, weights=weights).gamma
        full = hinf.synthesize(plant=plant, weights=weights, gamma_level=gamma_margin * gamma_opt)
    else:
        gamma_opt = None
        full = hinf.synthesize(plant=plant, weights=weights, gamma_level=gamma_level)
    reduction = stochastic_balanced_truncation(
        full.controller, order, alpha=keep_poles_above, marginal=marginal
    )
    reduced = reduction.reduced
    cost = hinf.mixed_sensitivity_cost(full.plant, reduced, full.weights)
    return ReducedRegulatorDesign(
        full=full,
        reduction=reduction,
        reduced_scaled=reduced,
        reduced_unscaled=hinf.unscaled_controller(reduced),
        cost=cost,
        full_unscaled=hinf.unscaled_controller(full.controller),
        gamma_optimal=gamma_opt,
    )


@lru_cache(maxsize=16)
def _paper_problem_design(gamma_margin, gamma_level, order, keep_poles_above, marginal):
    """The chain on eq. 11's plant with eqs. 10, 12, 13's weights, cached."""
    return _design(None, None, gamma_margin, gamma_level, order, keep_poles_above, marginal)


def design_regulator(
    plant=None,
    weights: hinf.MixedSensitivityWeights | None = None,
    *,
    gamma_margin: float = GAMMA_MARGIN,
    gamma_level: float | None = None,
    order: int = REDUCED_ORDER,
    keep_poles_above: float = KEEP_POLES_ABOVE,
    marginal: str = REDUCTION_MARGINAL,
) -> ReducedRegulatorDesign:
    """Synthesize (eq. 14) and reduce by stochastic balanced truncation (eq. 16).

    Parameters
    ----------
    plant : LTI, optional
        Scaled SISO plant ``trunk_motor_angle_scaled`` -> ``zmp_scaled``; default G_Pe (eq. 11).
    weights : MixedSensitivityWeights, optional
        Default: the paper's (eqs. 10, 12, 13).
    gamma_margin : float
        The full controller is the central one at ``gamma_margin * gamma_opt`` (>= 1).
    gamma_level : float, optional
        Skip the gamma search and synthesize at this level (``gamma_margin`` is then unused).
    order : int
        Order of the reduced controller, kept poles included.
    keep_poles_above : float
        BST stability boundary ``alpha``: poles with larger real part are kept exactly.
    marginal : {"factor", "split"}
        How the kept poles are handled (:func:`stochastic_balanced_truncation`).

    Returns
    -------
    ReducedRegulatorDesign
        The paper's problem (``plant`` and ``weights`` None) is computed once per setting.
    """
    gamma_margin = check_number("gamma_margin", gamma_margin, 1.0)
    order = check_int("order", order, 1)
    if gamma_level is not None:
        gamma_level = check_number("gamma_level", gamma_level, 0.0, lo_open=True)
    keep_poles_above = check_number("keep_poles_above", keep_poles_above, hi=0.0)
    if plant is None and weights is None:
        return _paper_problem_design(gamma_margin, gamma_level, order, keep_poles_above, marginal)
    return _design(plant, weights, gamma_margin, gamma_level, order, keep_poles_above, marginal)


@lru_cache(maxsize=8)
def design_reduced_regulator(order: int = REDUCED_ORDER) -> ReducedRegulatorDesign:
    """What the cascade runs as "our" controller: :func:`design_regulator` with its defaults."""
    return design_regulator(order=order)


def paper_regulator(equation: str = "eq16") -> ct.StateSpace:
    """The printed eq. 15 or eq. 16 controller, unscaled for the simulated prototype."""
    if equation == "eq16":
        return hinf.unscaled_controller(paper_models.controller_eq16())
    if equation == "eq15":
        return hinf.unscaled_controller(paper_models.controller_eq15())
    fail("equation", "'eq15' or 'eq16'", equation)


def smart_gain_ratio(trunk_motor_rad: float, params: PrototypeParams | None = None) -> float:
    """dq2/dgamma2 at ``trunk_motor_rad`` over its value at the centre (exact four-bar).

    Away from the centre the SMART curve flattens (Caballero et al. 2004, sec. 10): the same
    trunk motor motion moves the trunk, and so the ZMP, less. To first order the plant of
    eq. 9 scales by this ratio there.
    """
    p = PrototypeParams() if params is None else params
    linkage = SmartLinkage(p.trunk_smart)
    linkage.check_motor_angle(trunk_motor_rad)
    centre = p.trunk_smart.motor_angle_centre_rad
    return linkage.velocity_ratio(trunk_motor_rad) / linkage.velocity_ratio(centre)


@lru_cache(maxsize=8)
def design_end_regulator(trunk_offset_motor_rad: float = 250.0, order: int = REDUCED_ORDER):
    """C_red_E of Caballero et al. 2004, sec. 10: :func:`design_regulator` against eq. 11's
    plant scaled by the SMART gain ratio at ``centre + trunk_offset_motor_rad``.

    Returns ``(ratio, ReducedRegulatorDesign)``.
    """
    centre = PrototypeParams().trunk_smart.motor_angle_centre_rad
    ratio = smart_gain_ratio(centre + trunk_offset_motor_rad)
    plant = ct.ss(
        ratio * paper_models.plant_gpe(),
        inputs=["trunk_motor_angle_scaled"],
        outputs=["zmp_scaled"],
    )
    return ratio, design_regulator(plant=plant, order=order)
