"""The outer-loop design chain of section 7: mixed-sensitivity synthesis (eq. 14), stochastic
balanced truncation to sixth order (eq. 16), unscaling for the simulated prototype.

``design_reduced_regulator()`` is what the cascade runs when asked for "our" controller; the
paper's printed eq. 16 is :func:`paper_regulator`.
"""

from dataclasses import dataclass
from functools import lru_cache

import control as ct

from biped_zmp.design import hinf
from biped_zmp.paper import equations as paper_models
from biped_zmp.design.reduction import StochasticTruncationResult, stochastic_balanced_truncation

#: Synthesise slightly above the optimal level: at gamma_opt the central controller has a pole
#: at about -4e8 rad/s (a flat ||W_u C S|| plateau), which a 0.9 ms discrete loop cannot carry;
#: at 1.01 gamma_opt its fastest poles are -970 +- 971j rad/s and the cost rises 1 %.
GAMMA_MARGIN = 1.01

#: Keep the near-integrator (W_P's pole at -0.02) exactly and reduce the rest, as the paper's
#: eq. 16 evidently did (it factors out the integrator): see biped_zmp.design.reduction, "factor".
KEEP_POLES_ABOVE = -0.1


@dataclass(frozen=True)
class ReducedRegulatorDesign:
    """A synthesized and reduced outer-loop regulator, scaled and unscaled."""

    full: hinf.HinfDesign  # ninth order, on the scaled plant G_Pe
    reduction: StochasticTruncationResult
    reduced_scaled: ct.StateSpace  # zmp_error_scaled -> trunk_motor_angle_scaled
    reduced_unscaled: ct.StateSpace  # zmp_error [normalised] -> trunk_motor_angle [motor rad]
    cost: hinf.ClosedLoopCost  # of the reduced controller on G_Pe


@lru_cache(maxsize=8)
def design_reduced_regulator(order: int = 6) -> ReducedRegulatorDesign:
    """Synthesize (eq. 14), reduce by stochastic balanced truncation to ``order`` (eq. 16)."""
    optimal = hinf.synthesize()
    full = hinf.synthesize(gamma_level=GAMMA_MARGIN * optimal.gamma)
    reduction = stochastic_balanced_truncation(full.controller, order, alpha=KEEP_POLES_ABOVE,
                                               marginal="factor")
    reduced = reduction.reduced
    cost = hinf.mixed_sensitivity_cost(paper_models.plant_gpe(), reduced)
    return ReducedRegulatorDesign(full=full, reduction=reduction, reduced_scaled=reduced,
                                  reduced_unscaled=hinf.unscaled_controller(reduced), cost=cost)


def paper_regulator(equation: str = "eq16") -> ct.StateSpace:
    """The printed eq. 15 or eq. 16 controller, unscaled for the simulated prototype."""
    if equation == "eq16":
        return hinf.unscaled_controller(paper_models.controller_eq16())
    if equation == "eq15":
        return hinf.unscaled_controller(paper_models.controller_eq15())
    raise ValueError(f"equation = {equation!r} is outside the allowed range: 'eq15' or 'eq16'")


def smart_gain_ratio(trunk_motor_rad: float, params=None) -> float:
    """dq2/dgamma2 at ``trunk_motor_rad`` over its value at the centre (exact four-bar).

    Away from the centre the SMART curve flattens (section 10): the same trunk motor motion
    moves the trunk, and so the ZMP, less.  To first order the plant of eq. 9 scales by this
    ratio there.
    """
    from biped_zmp.model.params import PrototypeParams
    from biped_zmp.model.smart import SmartLinkage

    p = PrototypeParams() if params is None else params
    linkage = SmartLinkage(p.trunk_smart)
    linkage.check_motor_angle(trunk_motor_rad)
    centre = p.trunk_smart.motor_angle_centre_rad
    return linkage.velocity_ratio(trunk_motor_rad) / linkage.velocity_ratio(centre)


@lru_cache(maxsize=8)
def design_end_regulator(trunk_offset_motor_rad: float = 250.0, order: int = 6):
    """C_red_E of section 10: designed "the same way" as the centre regulator, against eq. 9
    scaled by the SMART gain ratio at ``centre + trunk_offset_motor_rad``.

    Returns ``(ratio, ReducedRegulatorDesign)``.
    """
    from biped_zmp.model.params import PrototypeParams

    centre = PrototypeParams().trunk_smart.motor_angle_centre_rad
    ratio = smart_gain_ratio(centre + trunk_offset_motor_rad)
    plant = ratio * paper_models.plant_gpe()
    plant = ct.ss(plant, inputs=["trunk_motor_angle_scaled"], outputs=["zmp_scaled"])
    optimal = hinf.synthesize(plant=plant)
    full = hinf.synthesize(plant=plant, gamma_level=GAMMA_MARGIN * optimal.gamma)
    reduction = stochastic_balanced_truncation(full.controller, order, alpha=KEEP_POLES_ABOVE,
                                               marginal="factor")
    cost = hinf.mixed_sensitivity_cost(plant, reduction.reduced)
    design = ReducedRegulatorDesign(full=full, reduction=reduction,
                                    reduced_scaled=reduction.reduced,
                                    reduced_unscaled=hinf.unscaled_controller(reduction.reduced),
                                    cost=cost)
    return ratio, design
