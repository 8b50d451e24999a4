"""The outer-loop design chain (Caballero et al. 2004, sec. 7.2): mixed-sensitivity synthesis
(eq. 14), stochastic balanced truncation to sixth order (eq. 16), unscaling for the simulated
prototype.

:func:`design_regulator` is the one place that designs "our" controller: the cascade
(:func:`design_reduced_regulator`, :func:`end_regulator`, :func:`design_end_regulator`) and the
robustness analysis (:func:`biped_zmp.design.robustness.our_controllers`) all call it. The
paper's printed eq. 15/16 is :func:`paper_regulator`. Why these defaults: ``docs/readings.md``
(gamma margin, the end regulator) and ``docs/reduction.md`` (the kept near-integrator,
``marginal="factor"``, the W_u roll-off).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import control as ct
import numpy as np

from biped_zmp.design import hinf
from biped_zmp.design.reduction import StochasticTruncationResult, stochastic_balanced_truncation
from biped_zmp.design.weights import ControlWeightRolloff, MixedSensitivityWeights
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.paper import equations as paper_models
from biped_zmp.util.validation import check_choice, check_int, check_number, fail

__all__ = [
    "GAMMA_MARGIN",
    "KEEP_POLES_ABOVE",
    "REDUCTION_MARGINAL",
    "REDUCED_ORDER",
    "ROLLOFF",
    "NYQUIST_RAD_S",
    "END_CENTRES",
    "END_METHODS",
    "ReducedRegulatorDesign",
    "EndRegulator",
    "design_regulator",
    "design_reduced_regulator",
    "paper_regulator",
    "smart_gain_ratio",
    "end_regulator",
    "design_end_regulator",
]

#: Synthesise slightly above the optimal level: at gamma_opt the central controller has a pole
#: at about -4e8 rad/s (a flat ||W_u C S|| plateau), which a 0.9 ms discrete loop cannot carry;
#: at 1.01 gamma_opt the cost rises 1 %.
GAMMA_MARGIN = 1.01

#: "Our" control weight: eq. 12's W_u = 0.15 below 10 rad/s, rising 1000-fold by 1e4 rad/s.
#: With eq. 12's constant instead, the reduced controller keeps poles at -970 +- 971j rad/s
#: and a speed-form high-frequency gain 412 times eq. 16's (``docs/reduction.md``).
ROLLOFF = ControlWeightRolloff()

#: Nyquist frequency of the 0.9 ms loop, pi / T [rad/s] (Caballero et al. 2004, sec. 8).
NYQUIST_RAD_S = float(np.pi / paper_models.SAMPLE_PERIOD_S)

#: ``end_regulator``'s centre designs and methods.
END_CENTRES = ("eq16", "ours")
END_METHODS = ("scaled_centre", "synthesis")

#: The ``rolloff`` argument's default: :data:`ROLLOFF` on the paper's weights, none on
#: weights given explicitly (they are used as given).
_DEFAULT = "default"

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
    rolloff: ControlWeightRolloff | None = None  # W_u's roll-off (None: eq. 12's constant)

    @property
    def gamma(self) -> float:
        """The level the full controller was synthesized at."""
        return self.full.gamma

    @property
    def bst_error_bound(self) -> float:
        """A-priori BST bound of the reduction (see :func:`stochastic_balanced_truncation`)."""
        return self.reduction.error_bound

    @property
    def high_frequency_gain(self) -> hinf.HighFrequencyGain:
        """Of the reduced, unscaled controller [motor rad/s per unit ZMP error for r = 1]."""
        return hinf.high_frequency_gain(self.reduced_unscaled)

    @property
    def fastest_reduced_pole_rad_s(self) -> float:
        """Largest |p| over the reduced controller's poles [rad/s]."""
        return float(np.max(np.abs(self.reduced_scaled.poles())))

    def summary(self) -> dict:
        """Orders, gammas, peaks, costs, the BST bound, the poles and the high-frequency gain,
        as plain numbers."""
        return {
            "rolloff": None if self.rolloff is None else self.rolloff.to_dict(),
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
            "fastest_reduced_pole_rad_s": self.fastest_reduced_pole_rad_s,
            "high_frequency_gain_unscaled": self.high_frequency_gain.to_dict(),
        }


def _design(
    plant, weights, gamma_margin, gamma_level, order, keep_poles_above, marginal, rolloff=None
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
        rolloff=rolloff,
    )


@lru_cache(maxsize=16)
def _paper_problem_design(gamma_margin, gamma_level, order, keep_poles_above, marginal, rolloff):
    """The chain on eq. 11's plant with eqs. 10, 12, 13's weights (W_u rolled off by
    ``rolloff`` unless None), cached."""
    weights = None if rolloff is None else MixedSensitivityWeights.paper().with_rolloff(rolloff)
    return _design(
        None, weights, gamma_margin, gamma_level, order, keep_poles_above, marginal, rolloff
    )


def design_regulator(
    plant=None,
    weights: hinf.MixedSensitivityWeights | None = None,
    *,
    gamma_margin: float = GAMMA_MARGIN,
    gamma_level: float | None = None,
    order: int = REDUCED_ORDER,
    keep_poles_above: float = KEEP_POLES_ABOVE,
    marginal: str = REDUCTION_MARGINAL,
    rolloff: ControlWeightRolloff | None | str = _DEFAULT,
) -> ReducedRegulatorDesign:
    """Synthesize (eq. 14) and reduce by stochastic balanced truncation (eq. 16).

    Parameters
    ----------
    plant : LTI, optional
        Scaled SISO plant ``trunk_motor_angle_scaled`` -> ``zmp_scaled``; default G_Pe (eq. 11).
    weights : MixedSensitivityWeights, optional
        Default: the paper's (eqs. 10, 12, 13), with W_u rolled off by ``rolloff``.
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
    rolloff : ControlWeightRolloff or None or "default"
        "default": :data:`ROLLOFF` when ``weights`` is None, none when ``weights`` is given
        (they are used as given). None: eq. 12's constant W_u (the paper's weights exactly).
        A :class:`ControlWeightRolloff`: applied to the constant W_u of ``weights`` (or of the
        paper's).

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
    if isinstance(rolloff, str) and rolloff == _DEFAULT:
        rolloff = ROLLOFF if weights is None else None
    elif rolloff is not None and not isinstance(rolloff, ControlWeightRolloff):
        fail("rolloff", "a ControlWeightRolloff, None or 'default'", rolloff)
    if plant is None and weights is None:
        return _paper_problem_design(
            gamma_margin, gamma_level, order, keep_poles_above, marginal, rolloff
        )
    if rolloff is not None:
        base = MixedSensitivityWeights.paper() if weights is None else weights
        weights = base.with_rolloff(rolloff)
    return _design(
        plant, weights, gamma_margin, gamma_level, order, keep_poles_above, marginal, rolloff
    )


@lru_cache(maxsize=8)
def design_reduced_regulator(
    order: int = REDUCED_ORDER, rolloff: ControlWeightRolloff | None | str = _DEFAULT
) -> ReducedRegulatorDesign:
    """What the cascade runs as "our" controller: :func:`design_regulator` with its defaults
    (``rolloff=None``: the paper's weights as printed, eq. 12's constant W_u)."""
    return design_regulator(order=order, rolloff=rolloff)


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


def _named_regulator(sys, name: str) -> ct.StateSpace:
    sys = ct.ss(sys)
    return ct.ss(
        sys.A, sys.B, sys.C, sys.D, inputs=["zmp_error"], outputs=["trunk_motor_angle"], name=name
    )


def _end_plant(ratio: float) -> ct.StateSpace:
    """Eq. 11's G_Pe scaled by the SMART gain ratio: the plant at the end operating point."""
    return ct.ss(
        ratio * paper_models.plant_gpe(),
        inputs=["trunk_motor_angle_scaled"],
        outputs=["zmp_scaled"],
    )


@dataclass(frozen=True)
class EndRegulator:
    """The end-region regulator C_red_E (Caballero et al. 2004, sec. 10) and how it was made."""

    ratio: float
    """SMART gain ratio at the end operating point over the centre (:func:`smart_gain_ratio`)."""
    regulator: ct.StateSpace
    """Unscaled: ``zmp_error`` [normalised ZMP, measured minus reference] ->
    ``trunk_motor_angle`` [motor rad], named ``C_red_E``."""
    method: str
    """One of :data:`END_METHODS`."""
    centre: str
    """The centre design whose S and T it keeps (``"scaled_centre"``); for ``"synthesis"`` a
    label only (the synthesis does not use the centre regulator)."""
    trunk_offset_motor_rad: float
    """End operating point [motor rad from the SMART centre]."""
    design: ReducedRegulatorDesign | None = None
    """The full chain for ``"synthesis"`` (None for ``"scaled_centre"``)."""

    @property
    def high_frequency_gain(self) -> hinf.HighFrequencyGain:
        """Of :attr:`regulator` (unscaled)."""
        return hinf.high_frequency_gain(self.regulator)


@lru_cache(maxsize=16)
def end_regulator(
    centre: str = "eq16",
    trunk_offset_motor_rad: float = 250.0,
    method: str = "scaled_centre",
    *,
    order: int = REDUCED_ORDER,
) -> EndRegulator:
    """C_red_E of Caballero et al. 2004, sec. 10, at ``centre + trunk_offset_motor_rad``.

    Parameters
    ----------
    centre : {"eq16", "ours"}
        The centre regulator: the printed eq. 16 or :func:`design_reduced_regulator`.
    trunk_offset_motor_rad : float
        End operating point [motor rad from the SMART centre], inside the SMART travel.
    method : {"scaled_centre", "synthesis"}
        ``"scaled_centre"``: the centre regulator divided by the SMART gain ratio there. To
        first order the plant there is ratio G_P, so the loop (ratio G_P)(C/ratio) = G_P C is
        the centre's: the same S and T at the end point. ``"synthesis"``: "another regulator,
        synthesized in similar way" (sec. 10), :func:`design_regulator` on ratio G_Pe with the
        default weights (eqs. 10, 12, 13 and :data:`ROLLOFF`).
    order : int
        Reduced order (``"synthesis"``, and the centre for ``centre="ours"``).

    Returns
    -------
    EndRegulator
    """
    check_choice("centre", centre, END_CENTRES)
    check_choice("method", method, END_METHODS)
    offset = check_number("trunk_offset_motor_rad", trunk_offset_motor_rad, unit="motor rad")
    ratio = smart_gain_ratio(PrototypeParams().trunk_smart.motor_angle_centre_rad + offset)
    design = None
    if method == "synthesis":
        design = design_regulator(plant=_end_plant(ratio), order=order)
        regulator = design.reduced_unscaled
    elif centre == "eq16":
        regulator = paper_regulator("eq16") * (1.0 / ratio)
    else:
        regulator = design_reduced_regulator(order).reduced_unscaled * (1.0 / ratio)
    return EndRegulator(
        ratio=ratio,
        regulator=_named_regulator(regulator, "C_red_E"),
        method=method,
        centre=centre,
        trunk_offset_motor_rad=offset,
        design=design,
    )


@lru_cache(maxsize=8)
def design_end_regulator(trunk_offset_motor_rad: float = 250.0, order: int = REDUCED_ORDER):
    """C_red_E by synthesis: :func:`end_regulator` with ``method="synthesis"`` (eq. 11's plant
    scaled by the SMART gain ratio at ``centre + trunk_offset_motor_rad``, the default
    weights). Returns ``(ratio, ReducedRegulatorDesign)``."""
    end = end_regulator("ours", trunk_offset_motor_rad, "synthesis", order=order)
    return end.ratio, end.design
