"""The paper's design method on measured frequency responses, one operating point at a time.

Caballero et al. 2004, secs. 7.1-7.2 and sec. 10: given the families and their nominal fit
(eq. 9's form, by :func:`biped_zmp.sysid.nominal_fit.fit_nominal_model`): multiplicative
uncertainty cover (eq. 10) -> mixed-sensitivity synthesis and balanced stochastic truncation
(eqs. 14-16, by :func:`biped_zmp.design.chain.design_regulator`) -> unscaling -> small-gain
check -> a sampled regulator. :func:`design_from_nominal` designs one operating point.
Method and formats: ``docs/measured_design.md``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import control as ct
import numpy as np

from biped_zmp.controllers.discrete_regulator import (
    DiscreteRegulator,
    discretize_regulator,
)
from biped_zmp.design import chain
from biped_zmp.design.frd import frd_response, operating_point_label
from biped_zmp.design.hinf import unscaled_controller, zpk_data
from biped_zmp.design.measured_config import (
    ABOVE_DATA_FACTORS,
    AUTO_COVER_TOLERANCE_DB,
    COVER_ORDER_AUTO,
    DesignConfig,
    _band_mask,
    _text,
    check_config_against_data,
)
from biped_zmp.design.robustness import SmallGainResult, member_loop_analysis, small_gain_test
from biped_zmp.design.uncertainty import UncertaintyCover, fit_magnitude_weight, uncertainty_cover
from biped_zmp.design.weights import (
    MixedSensitivityWeights,
)
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import (
    fail,
)

__all__ = [
    "MeasuredDesign",
    "design_from_nominal",
    "small_gain_text",
]


def _resp(sys, omega) -> np.ndarray:
    return np.asarray(ct.frequency_response(sys, omega).complex).reshape(-1)


# ------------------------------------------------------------------------------ the steps
def _conservatism_db(cover: UncertaintyCover) -> float:
    """Mean excess of |W_G| over the data envelope [dB] (floored like the fit's target)."""
    floor = 1e-3 * float(cover.bound.max())
    return float(np.mean(20 * np.log10(cover.weight_magnitude / np.maximum(cover.bound, floor))))


def _cover_weights(cover: UncertaintyCover, config: DesignConfig) -> MixedSensitivityWeights:
    return MixedSensitivityWeights(
        w_g=cover.weight, w_p=config.weights.performance.transfer_function(), w_u=config.weights.w_u
    )


def _cover_of_order(families, model, order: int, config: DesignConfig) -> UncertaintyCover:
    """:func:`uncertainty_cover`, refitted to also reach ``uncertainty_above_data`` above the
    data when that is set (the data points stay the ones it must bound)."""
    cover = uncertainty_cover(families, model, order=order)
    level = config.uncertainty_above_data
    if level is None:
        return cover
    extra = cover.omega[-1] * np.asarray(ABOVE_DATA_FACTORS)
    weight, info = fit_magnitude_weight(
        np.concatenate([cover.omega, extra]),
        np.concatenate([cover.bound, np.full(extra.size, float(level))]),
        order,
    )
    info.update(above_data_rad_s=extra.tolist(), above_data_level=float(level))
    return UncertaintyCover(
        weight=weight, omega=cover.omega, deviations=cover.deviations, bound=cover.bound, info=info
    )


def _bst_order(config: DesignConfig) -> int:
    """The order the BST reduces to: the regulator's, less the roll-off pole if any."""
    return config.reduced_order - (1 if config.weights.w_u_rolloff_rad_s is not None else 0)


def _fixed_controller_states(model, config: DesignConfig) -> int:
    """States of the synthesised controller besides W_G's: the plant's, W_P's one and the
    roll-off pole's."""
    plant = len(np.atleast_1d(model.den[0][0])) - 1
    return plant + 1 + (config.reduced_order - _bst_order(config))


def _cover(families, model, config: DesignConfig, n_freq: int, where: str):
    """(cover, weights, scan): W_G bounding every point, at the chosen or the scanned order.

    The order must leave the synthesised controller above the BST order (something to
    reduce); an "auto" scan starts at the lowest such order.
    """
    fixed = _fixed_controller_states(model, config)
    lowest = max(1, _bst_order(config) + 1 - fixed)
    if config.cover_order != COVER_ORDER_AUTO and config.cover_order < lowest:
        fail(
            f"{where}DesignConfig.reduced_order",
            "an order below the synthesised "
            f"controller's {fixed + config.cover_order} states ({fixed} of the plant, W_P and "
            f"roll-off, {config.cover_order} of W_G), or cover_order >= {lowest}",
            config.reduced_order,
        )
    if config.cover_order != COVER_ORDER_AUTO:
        try:
            cover = _cover_of_order(families, model, int(config.cover_order), config)
            return cover, _cover_weights(cover, config), []
        except (RuntimeError, ValueError) as error:
            fail(
                f"{where}DesignConfig.cover_order",
                "an order whose cover is stable, minimum phase and biproper, or 'auto' ("
                + " ".join(str(error).split())
                + ")",
                config.cover_order,
            )
    scan, found = [], []
    for order in range(lowest, min(config.max_cover_order, n_freq - 1) + 1):
        try:
            cover = _cover_of_order(families, model, order, config)
            weights = _cover_weights(cover, config)
        except (RuntimeError, ValueError) as error:
            scan.append({"order": order, "usable": False, "reason": " ".join(str(error).split())})
            continue
        excess = _conservatism_db(cover)
        scan.append({"order": order, "usable": True, "mean_excess_db": excess})
        found.append((order, excess, cover, weights))
    if not found:
        fail(
            f"{where}DesignConfig.cover_order",
            f"an order in [{lowest}, max_cover_order] "
            "whose cover is stable, minimum phase and biproper (none was)",
            COVER_ORDER_AUTO,
        )
    best = min(excess for _, excess, _, _ in found)
    order, _, cover, weights = next(f for f in found if f[1] <= best + AUTO_COVER_TOLERANCE_DB)
    return cover, weights, scan


def _scaled_plant(model, config: DesignConfig) -> ct.StateSpace:
    """G_Pe = (Du/De) G_P (eq. 11), times the roll-off filter F if any."""
    plant = ct.ss(config.weights.scaling.gain * model)
    f = config.weights.rolloff_filter()
    if f is not None:
        plant = plant * f
    return ct.ss(
        plant.A,
        plant.B,
        plant.C,
        plant.D,
        inputs=["trunk_motor_angle_scaled"],
        outputs=["zmp_scaled"],
        name="G_Pe_measured",
    )


def _synthesize(plant, weights, config: DesignConfig, where: str):
    """:func:`biped_zmp.design.chain.design_regulator`; returns (design, marginal used)."""
    order = _bst_order(config)
    kw = dict(
        gamma_margin=config.gamma_margin,
        gamma_level=config.gamma_level,
        order=order,
        keep_poles_above=config.keep_poles_above,
    )
    tries = ("factor", "split") if config.marginal == "auto" else (config.marginal,)
    for k, marginal in enumerate(tries):
        try:
            return chain.design_regulator(plant, weights, marginal=marginal, **kw), marginal
        except ValueError as error:  # the BST's order or marginal limits
            if k + 1 < len(tries):
                continue
            raise ValueError(
                f"{where}DesignConfig.reduced_order = {config.reduced_order} with "
                f"marginal = {marginal!r}: " + " ".join(str(error).split())
            ) from None
        except RuntimeError as error:
            raise RuntimeError(
                f"{where}synthesis failed: " + " ".join(str(error).split())
            ) from None


def _unscaled(controller, config: DesignConfig, name: str) -> ct.StateSpace:
    """The controller on the unscaled plant: (Du/De) C, times the roll-off filter F if any."""
    c = unscaled_controller(controller, config.weights.scaling)
    f = config.weights.rolloff_filter()
    if f is not None:
        c = f * c
    return ct.ss(c.A, c.B, c.C, c.D, inputs=["zmp_error"], outputs=["trunk_motor_angle"], name=name)


def _crossover_rad_s(model, controller) -> float:
    """Highest frequency [rad/s] where |G_P C| >= 1 on 1e-2..1e4 rad/s (nan if none)."""
    grid = np.logspace(-2.0, 4.0, 3000)
    gain = np.abs(_resp(model, grid) * _resp(controller, grid))
    above = grid[gain >= 1.0]
    return float(above.max()) if above.size else math.nan


def _discrete_loop_radius(model, discrete_position: ct.StateSpace, period_s: float) -> float:
    """Spectral radius of the sampled loop: the plant held (ZOH, ideal trunk servo) and the
    sampled controller, e = zmp - zmp_ref (positive feedback of G C)."""
    g = ct.sample_system(ct.ss(model), period_s, method="zoh")
    loop = ct.feedback(g * discrete_position, ct.ss([], [], [], [[1.0]], period_s), sign=1)
    return float(np.max(np.abs(np.linalg.eigvals(loop.A)))) if loop.nstates else 0.0


# ------------------------------------------------------------------------------ result
def _matrices(sys: ct.StateSpace) -> dict:
    return {
        "A": np.asarray(sys.A).tolist(),
        "B": np.asarray(sys.B).tolist(),
        "C": np.asarray(sys.C).tolist(),
        "D": np.asarray(sys.D).tolist(),
    }


def _num_den(sys) -> dict:
    tf = ct.tf(sys)
    return {
        "num": np.atleast_1d(np.asarray(tf.num[0][0], float)).tolist(),
        "den": np.atleast_1d(np.asarray(tf.den[0][0], float)).tolist(),
    }


def _complex_list(values) -> list:
    return [[float(v.real), float(v.imag)] for v in np.sort_complex(np.atleast_1d(values))]


@dataclass(eq=False)
class MeasuredDesign:
    """One operating point's design from measured families (:func:`design_from_families`)."""

    operating_point: object
    """Trunk motor angle [motor rad], or a label."""
    config: DesignConfig
    families: dict = field(repr=False)
    """amplitude [motor rad] -> FRD (trunk motor angle -> normalised ZMP)."""
    nominal: object
    """The fitted G_P (eq. 9's form): a :class:`biped_zmp.sysid.nominal_fit.NominalFit`."""
    cover: UncertaintyCover
    """W_G bounding every |G_i/G_P - 1| (eq. 10's construction)."""
    cover_scan: list
    """Orders tried by an "auto" cover (empty otherwise)."""
    weights: MixedSensitivityWeights
    regulator: chain.ReducedRegulatorDesign
    """Synthesis and BST on the scaled plant (with the roll-off filter, if any)."""
    marginal: str
    """How the BST treated the kept poles ("factor" or "split")."""
    controller: ct.StateSpace
    """Reduced regulator on the unscaled plant: ``zmp_error`` [normalised, measured minus
    reference] -> ``trunk_motor_angle`` [motor rad]."""
    full_controller: ct.StateSpace
    small_gain: SmallGainResult
    """||W_G T|| of the reduced regulator on G_P against the cover."""
    small_gain_full: SmallGainResult
    member_loops: dict = field(repr=False)
    """Per family member: the loop -G_i C, its distance to -1, the member-wise index."""
    discrete: DiscreteRegulator
    """The sampled speed regulator the cascade runs (R(s) = s C(s), eq. 17)."""
    discrete_position: ct.StateSpace
    """C sampled by ``config.discretization`` (z-domain position controller)."""
    discrete_loop_spectral_radius: float
    """< 1: the sampled loop on the held G_P (ideal trunk servo) is stable."""
    crossover_rad_s: float
    """Highest loop-gain crossover |G_P C| = 1 [rad/s]; above the data the design rests on
    the cover's extrapolation."""
    warnings: tuple = ()
    """Every note of the design, one line each (the failed checks first)."""
    failed_checks: tuple = ()
    """The notes that fail the design (small gain, a cover set by a left-out point)."""
    left_out: np.ndarray | None = field(default=None, repr=False)
    """members x frequencies: the points the fit left out (True), or None."""

    @property
    def label(self) -> str:
        return operating_point_label(self.operating_point)

    @property
    def amplitudes(self) -> list:
        return list(self.families)

    def to_dict(self) -> dict:
        """Everything ``design.json`` holds for this operating point, in plain numbers."""
        n, cfg = self.nominal, self.config
        omega = frd_response(next(iter(self.families.values())))[0]
        summary = self.regulator.summary()
        zeros, poles, gain = zpk_data(self.controller)
        du_over_de = cfg.weights.scaling.gain
        sg = self.small_gain.to_dict()
        eq9_c3, eq9_c0 = pm.G_P_NUM[0], -pm.G_P_NUM[-1]
        return {
            "operating_point": self.operating_point,
            "operating_point_label": self.label,
            "data": {
                "amplitudes_motor_rad": self.amplitudes,
                "n_frequencies": int(omega.size),
                "frequency_range_rad_s": [float(omega[0]), float(omega[-1])],
                "fit_band_rad_s": list(cfg.band_rad_s),
                "points_in_band_per_family": int(_band_mask(omega, cfg.band_rad_s).sum()),
                "points_left_out_of_fit": [
                    [float(a), float(omega[k])]
                    for i, a in enumerate(self.amplitudes)
                    for k in np.flatnonzero(self.left_out[i])
                ]
                if self.left_out is not None
                else [],
            },
            "nominal": {
                "form": cfg.nominal,
                "denominator_source": n.denominator_source,
                "c3": n.c3,
                "c0": n.c0,
                "c3_normalised": n.rigid.c3_normalised,
                "c0_normalised": n.rigid.c0_normalised,
                "numerator": n.numerator.tolist(),
                "denominator": n.denominator.tolist(),
                "rhp_zero_rad_s": n.rhp_zero_rad_s,
                "dc_gain": -n.rigid.c0_normalised,
                "poles": _complex_list(np.roots(n.denominator)),
                "weighted_rms_relative_error": n.rigid.weighted_rms_relative_error,
                "points_used": n.rigid.n_points,
                "lag_group_delay_s": n.lag_group_delay_s,
                "relative_to_eq9": {"c3": n.c3 / eq9_c3 - 1.0, "c0": n.c0 / eq9_c0 - 1.0},
            },
            "cover": {
                "order": int(self.cover.info["order"]),
                **_num_den(self.cover.weight),
                "bounds_all_points": self.cover.covers(),
                "min_ratio_to_data": float(self.cover.info["min_ratio"]),
                "stable": self.cover.info["stable"],
                "minimum_phase": self.cover.info["minimum_phase"],
                "dc_gain": float(abs(np.squeeze(ct.evalfr(self.cover.weight, 0)))),
                "largest_deviation": float(self.cover.bound.max()),
                "above_data_level": cfg.uncertainty_above_data,
                "hf_gain": float(abs(np.squeeze(ct.evalfr(self.cover.weight, 1e6)))),
                "mean_excess_db": _conservatism_db(self.cover),
                "order_scan": self.cover_scan,
            },
            "weights": {
                "w_p": _num_den(self.weights.w_p),
                **{
                    k: getattr(cfg.weights, k)
                    for k in (
                        "peak_sensitivity",
                        "steady_state_error",
                        "bandwidth_rad_s",
                        "w_u",
                        "w_u_rolloff_rad_s",
                        "du_motor",
                        "de_zmp",
                    )
                },
                "du_over_de": du_over_de,
            },
            "synthesis": {
                "gamma_optimal": self.regulator.gamma_optimal,
                "gamma": self.regulator.gamma,
                "gamma_margin": cfg.gamma_margin,
                "full_order": self.regulator.full.order,
                "full_costs": dict(
                    zip(("w_g_t", "w_p_s", "w_u_c_s"), summary["full_peaks"]),
                    stacked=summary["full_cost"],
                ),
                "reduced_costs": dict(
                    zip(("w_g_t", "w_p_s", "w_u_c_s"), summary["reduced_peaks"]),
                    stacked=summary["reduced_cost"],
                ),
                "reduced_stable": summary["reduced_stable"],
                "bst_order": self.regulator.reduction.order,
                "bst_error_bound": summary["bst_error_bound"],
                "bst_marginal": self.marginal,
                "bst_alpha": summary["bst_alpha"],
                "bst_hankel_singular_values": self.regulator.reduction.hankel_singular_values.tolist(),
            },
            "small_gain": {"reduced": sg, "full": self.small_gain_full.to_dict()},
            "member_loops": {
                str(k): {kk: v for kk, v in m.items() if kk not in ("omega", "L")}
                for k, m in self.member_loops.items()
            },
            "controller": {
                "order": int(self.controller.nstates),
                "error": "zmp - zmp_ref [normalised ZMP]",
                "output": "trunk motor angle set point [motor rad]",
                "continuous": {
                    **_num_den(self.controller),
                    **_matrices(self.controller),
                    "zeros": _complex_list(zeros),
                    "poles": _complex_list(poles),
                    "gain": gain,
                    "gain_scaled": gain / du_over_de,
                },
                "discrete": {
                    "method": cfg.discretization,
                    "sample_period_s": cfg.sample_period_s,
                    **_num_den(self.discrete_position),
                    **_matrices(self.discrete_position),
                },
                "discrete_speed_regulator": {
                    "method": self.discrete.method,
                    "sample_period_s": self.discrete.sample_period_s,
                    "A": self.discrete.A.tolist(),
                    "B": self.discrete.B.tolist(),
                    "C": self.discrete.C.tolist(),
                    "D": self.discrete.D,
                    "K": self.discrete.K.tolist(),
                    "integrator_gain": self.discrete.integrator_gain,
                },
                "full_order": int(self.full_controller.nstates),
            },
            "discrete_loop": {
                "spectral_radius": self.discrete_loop_spectral_radius,
                "stable": self.discrete_loop_spectral_radius < 1.0,
            },
            "loop": {
                "crossover_rad_s": self.crossover_rad_s,
                "crossover_above_data": bool(self.crossover_rad_s > omega[-1]),
            },
            "warnings": list(self.warnings),
            "failed_checks": list(self.failed_checks),
        }


def design_from_nominal(
    families: dict,
    nominal,
    config: DesignConfig | None = None,
    *,
    left_out: dict | None = None,
    operating_point=None,
    source: str | None = None,
) -> MeasuredDesign:
    """The design chain on one operating point's measured families and their nominal fit.

    Parameters
    ----------
    families : dict
        amplitude [motor rad] -> SISO FRD of trunk motor angle [motor rad] -> normalised ZMP,
        all on one frequency grid (e.g. one entry of
        :func:`biped_zmp.sysid.frd_csv.read_frd_csv`, or ``IdentificationResult.families``).
    nominal : biped_zmp.sysid.nominal_fit.NominalFit
        G_P fitted to these families (``fit_nominal_model``; the caller fits it, so identify
        and design share one fit).
    config : DesignConfig, optional
        Default: the paper's choices.
    left_out : dict, optional
        amplitude -> bool array over the grid: the points the fit left out (an amplifier
        that saturated). The cover still bounds them (they were measured); a cover whose
        largest deviation sits on one is reported in :attr:`MeasuredDesign.failed_checks`.
    operating_point : float or str, optional
        Trunk motor angle [motor rad] or a label, for the result and the messages.
    source : str, optional
        Where the data came from (a file name), for the messages.

    Returns
    -------
    MeasuredDesign

    Raises
    ------
    ValueError
        Data or choices that do not fit (one line naming the source, the operating point and
        the field; :func:`check_config_against_data`).
    RuntimeError
        No stabilising controller for these weights and this cover.
    """
    config = DesignConfig() if config is None else config
    label = operating_point_label(operating_point) if operating_point is not None else None
    where = "".join(f"{p}: " for p in (source, label and f"operating point {label}") if p)
    checked = check_config_against_data(config, families, where=where)
    families = {k: v for k, v in families.items()}
    flagged = _flag_array(families, left_out, checked["omega"].size, where)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cover, weights, scan = _cover(families, nominal.model, config, checked["omega"].size, where)
        regulator, marginal = _synthesize(
            _scaled_plant(nominal.model, config), weights, config, where
        )
        controller = _unscaled(regulator.reduced_scaled, config, "C_red_measured")
        full = _unscaled(regulator.full.controller, config, "C_full_measured")
        small_gain = small_gain_test(
            nominal.model, controller, cover.weight, names=("reduced", label or "G_P", "W_G cover")
        )
        small_gain_full = small_gain_test(
            nominal.model, full, cover.weight, names=("full", label or "G_P", "W_G cover")
        )
        loops = member_loop_analysis(
            {f"A = {_text(a)} motor rad": f for a, f in families.items()}, nominal.model, controller
        )
        try:
            discrete = discretize_regulator(
                controller,
                config.sample_period_s,
                config.discretization,
                "position",
                name=f"{where}regulator",
            )
        except ValueError as error:
            raise ValueError(" ".join(str(error).split())) from None
        discrete_position = ct.sample_system(
            controller, config.sample_period_s, method=config.discretization
        )
        radius = _discrete_loop_radius(nominal.model, discrete_position, config.sample_period_s)
    notes = [
        f"{w.category.__name__}: {' '.join(str(w.message).split())}"
        for w in caught
        if not issubclass(w.category, DeprecationWarning)
    ]
    crossover = _crossover_rad_s(nominal.model, controller)
    w_max = float(checked["omega"][-1])
    if crossover > w_max:
        notes.append(
            f"the loop gain crosses 1 at {crossover:.3g} rad/s, above the highest "
            f"measured frequency {w_max:.3g} rad/s: there the design rests on the "
            "cover's extrapolation (DesignConfig.uncertainty_above_data, or data at "
            "higher frequencies, bound it)"
        )
    failed = _failed_checks(
        small_gain, small_gain_full, controller.nstates, full.nstates, cover, flagged, families
    )
    notes = failed + notes
    return MeasuredDesign(
        operating_point=operating_point,
        config=config,
        families=families,
        nominal=nominal,
        cover=cover,
        cover_scan=scan,
        weights=weights,
        regulator=regulator,
        marginal=marginal,
        controller=controller,
        full_controller=full,
        small_gain=small_gain,
        small_gain_full=small_gain_full,
        member_loops=loops,
        discrete=discrete,
        discrete_position=discrete_position,
        discrete_loop_spectral_radius=radius,
        crossover_rad_s=crossover,
        warnings=tuple(dict.fromkeys(notes)),
        failed_checks=tuple(failed),
        left_out=flagged,
    )


def _flag_array(families: dict, left_out, n: int, where: str) -> np.ndarray:
    """``left_out`` as a bool array (members x frequencies), all False without it."""
    flags = np.zeros((len(families), n), bool)
    for i, amplitude in enumerate(families):
        mask = None if left_out is None else left_out.get(amplitude)
        if mask is None:
            continue
        mask = np.asarray(mask, bool).reshape(-1)
        if mask.size != n:
            fail(f"{where}left_out[{amplitude!r}]", f"{n} flags (one per frequency)", mask.size)
        flags[i] = mask
    return flags


def small_gain_text(small_gain: SmallGainResult) -> str:
    """``||W_G T|| = peak at w rad/s``, or, when the regulator does not stabilise the fitted
    G_P (the norm is then infinite at no frequency, which says nothing of why), that."""
    if not small_gain.nominal_stable:
        return "||W_G T|| undefined: the reduced regulator does not stabilise the fitted G_P"
    return f"||W_G T|| = {small_gain.peak:.4g} at {small_gain.peak_frequency_rad_s:.4g} rad/s"


def _failed_checks(
    small_gain, small_gain_full, order: int, full_order: int, cover, flagged, families: dict
) -> list:
    """The one-line findings that make ``biped-zmp design`` exit non-zero: the small-gain
    test failed (with its cause when the order-``order`` reduced regulator does not
    stabilise the fitted G_P: whether the order-``full_order`` one does, and where the data
    are farthest from the fit), or the cover's largest deviation sits on a point the fit left
    out."""
    out = []
    i, k = np.unravel_index(int(np.argmax(cover.deviations)), cover.deviations.shape)
    if not small_gain.nominal_stable:
        held = (
            f"the full order-{full_order} regulator does, with ||W_G T|| = "
            f"{small_gain_full.peak:.4g}"
            if small_gain_full.nominal_stable
            else f"nor does the full order-{full_order} one"
        )
        out.append(
            f"robust stability NOT shown: the order-{order} reduced regulator does not "
            f"stabilise the fitted G_P ({held}): raise the reduced order (--order, "
            f"DesignConfig.reduced_order), or check the data for an outlier (the largest "
            f"deviation from the fit, {cover.deviations[i, k]:.3g}, is at A = "
            f"{_text(list(families)[i])} motor rad, {cover.omega[k]:.4g} rad/s)"
        )
    elif not small_gain.passes:
        out.append(
            f"robust stability NOT shown: the small-gain test {small_gain_text(small_gain)} "
            "is not < 1"
        )
    if flagged.any() and flagged[i, k]:
        out.append(
            f"the cover is set by a point the fit left out: its largest deviation "
            f"{cover.deviations[i, k]:.4g} is at A = {_text(list(families)[i])} motor rad, "
            f"{cover.omega[k]:.4g} rad/s (flagged in the data: the amplifier saturated)"
        )
    return out
