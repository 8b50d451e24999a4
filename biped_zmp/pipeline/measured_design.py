"""The paper's design method on measured frequency responses, one operating point at a time.

Caballero et al. 2004, secs. 7.1-7.2 and sec. 10: families measured at several amplitudes ->
weighted least-squares nominal fit (eq. 9's form) -> multiplicative uncertainty cover
(eq. 10) -> mixed-sensitivity synthesis and balanced stochastic truncation (eqs. 14-16, by
:func:`biped_zmp.design.chain.design_regulator`) -> small-gain check -> a sampled regulator
per operating region. :class:`DesignConfig` holds the choices, :func:`design_from_families`
designs one operating point, :func:`write_design_outputs` writes ``design.json``,
``design.md``, ``schedule.yaml`` and the figures. Method and formats:
``docs/measured_design.md``.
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
from biped_zmp.design.frd import frd_response
from biped_zmp.design.hinf import unscaled_controller, zpk_data
from biped_zmp.design.robustness import SmallGainResult, member_loop_analysis, small_gain_test
from biped_zmp.design.uncertainty import UncertaintyCover, fit_magnitude_weight, uncertainty_cover
from biped_zmp.design.weights import (
    MixedSensitivityWeights,
)
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline.measured_config import (
    ABOVE_DATA_FACTORS,
    AUTO_COVER_TOLERANCE_DB,
    COVER_ORDER_AUTO,
    DesignConfig,
    _band_mask,
    _text,
    check_config_against_data,
)
from biped_zmp.sysid.frd_csv import operating_point_label
from biped_zmp.sysid.nominal_fit import (
    NominalFit,
    fit_denominator,
    fit_lag_group_delay,
    fit_rigid_numerator,
)
from biped_zmp.util.validation import (
    fail,
    is_number,
)

__all__ = [
    "MeasuredDesign",
    "design_from_families",
    "design_operating_points",
    "regulator_schedule",
    "schedule_switching",
    "SCHEDULE_HYSTERESIS_MOTOR_RAD",
]

#: Widest hysteresis band a schedule puts on a region boundary [motor rad]: the centre/end
#: default of :class:`~biped_zmp.controllers.zmp_controller.ZmpControllerParams`.
SCHEDULE_HYSTERESIS_MOTOR_RAD = 20.0


def _resp(sys, omega) -> np.ndarray:
    return np.asarray(ct.frequency_response(sys, omega).complex).reshape(-1)


# ------------------------------------------------------------------------------ the steps
def _fit_nominal(families: dict, config: DesignConfig, where: str) -> NominalFit:
    """Eq. 9's procedure (as :func:`biped_zmp.sysid.nominal_fit.fit_nominal_model`) on the band."""
    fit_kw = dict(band_rad_s=config.band_rad_s, rigid_corner_rad_s=config.rigid_corner_rad_s)
    try:
        rigid0 = fit_rigid_numerator(families, **fit_kw)
        levy = None
        if config.nominal == "general":
            levy = fit_denominator(
                families, rigid0, order=config.denominator_order, band_rad_s=config.band_rad_s
            )
            poles = np.roots(levy)
            if not (np.all(np.isfinite(levy)) and np.all(poles.real < 0)):
                fail(
                    f"{where}DesignConfig.nominal",
                    "data whose fitted denominator of order "
                    f"{config.denominator_order} is stable (poles "
                    f"{np.round(np.sort_complex(poles), 4).tolist()}); use 'rigid' or another "
                    "denominator_order",
                    config.nominal,
                )
            den, source = levy, "fitted"
        else:
            den, source = np.array(pm.G_P_DEN, float), "eq9"
        a0 = float(den[-1])
        rigid = fit_rigid_numerator(families, lag=ct.tf([a0], den), **fit_kw)
    except ValueError as error:
        if str(error).startswith(where) and where:
            raise
        raise ValueError(f"{where}{error}") from None
    lag_band = (config.band_rad_s[0], min(config.band_rad_s[1], 4 * math.pi))
    try:
        delay = fit_lag_group_delay(families, rigid0, band_rad_s=lag_band)
    except ValueError:  # fewer than 2 points in the low band: the delay is only reported
        delay = math.nan
    num = np.array([rigid.c3_normalised * a0, 0.0, -rigid.c0_normalised * a0])
    model = ct.tf(num, den, inputs="trunk_motor_angle", outputs="zmp", name="G_P_measured")
    return NominalFit(
        rigid=rigid,
        numerator=num,
        denominator=np.asarray(den, float),
        model=model,
        denominator_source=source,
        lag_group_delay_s=delay,
        fitted_denominator=levy,
        rigid_without_lag=rigid0,
    )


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
    nominal: NominalFit
    """The fitted G_P (eq. 9's form)."""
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
        }


def design_from_families(
    families: dict,
    config: DesignConfig | None = None,
    *,
    operating_point=None,
    source: str | None = None,
) -> MeasuredDesign:
    """The design chain on one operating point's measured families.

    Parameters
    ----------
    families : dict
        amplitude [motor rad] -> SISO FRD of trunk motor angle [motor rad] -> normalised ZMP,
        all on one frequency grid (e.g. one entry of
        :func:`biped_zmp.sysid.frd_csv.read_frd_csv`, or ``IdentificationResult.families``).
    config : DesignConfig, optional
        Default: the paper's choices.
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
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        nominal = _fit_nominal(families, config, where)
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
    if not small_gain.nominal_stable:
        notes.append(
            "the reduced regulator does not stabilise the fitted G_P: raise "
            "DesignConfig.reduced_order"
        )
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
    )


def design_operating_points(
    families_by_point: dict,
    config: DesignConfig | None = None,
    *,
    source: str | None = None,
    progress=None,
) -> dict:
    """:func:`design_from_families` for every operating point; ``{point: MeasuredDesign}``."""
    if not families_by_point:
        fail(
            f"{source + ': ' if source else ''}operating points",
            "at least one operating point with data",
            families_by_point,
        )
    out = {}
    for point, families in families_by_point.items():
        out[point] = design_from_families(families, config, operating_point=point, source=source)
        if progress is not None:
            d = out[point]
            progress(
                f"operating point {d.label}: c3 = {d.nominal.c3:.4g}, c0 = "
                f"{d.nominal.c0:.4g}, gamma = {d.regulator.gamma:.4g}, ||W_G T|| = "
                f"{d.small_gain.peak:.3f}"
            )
    return out


# ------------------------------------------------------------------------------ schedule
def schedule_switching(points, centre_motor_rad: float = pm.MOTOR_CENTRE_RAD[1]):
    """How the outer loop switches among the regulators of numeric operating points, or None.

    :class:`~biped_zmp.controllers.zmp_controller.ZmpHinfController` switches on the distance
    of the trunk set point from the SMART centre (sec. 10), so the regions are ordered by
    ``|point - centre|``; the boundaries are the midpoints between neighbouring distances
    and each band is at most :data:`SCHEDULE_HYSTERESIS_MOTOR_RAD` wide, narrowed to half
    the distance to either neighbouring boundary (bands never overlap, the first stays
    above 0). None when a point is a label or two points lie at one distance.
    """
    if not points or not all(is_number(p) for p in points):
        return None
    distance = {float(p): abs(float(p) - centre_motor_rad) for p in points}
    order = sorted(distance, key=distance.get)
    d = [distance[p] for p in order]
    if any(b - a <= 1e-9 for a, b in zip(d, d[1:])):
        return None
    thresholds = [0.5 * (a + b) for a, b in zip(d, d[1:])]
    widths = []
    for i, t in enumerate(thresholds):
        below = t - (thresholds[i - 1] if i else 0.0)
        above = thresholds[i + 1] - t if i + 1 < len(thresholds) else math.inf
        widths.append(min(SCHEDULE_HYSTERESIS_MOTOR_RAD, 0.5 * below, 0.5 * above))
    return {
        "on": "|trunk motor set point - trunk_centre_motor_rad| [motor rad]",
        "trunk_centre_motor_rad": float(centre_motor_rad),
        "region_order": [operating_point_label(p) for p in order],
        "thresholds_motor_rad": thresholds,
        "hysteresis_motor_rad": widths,
    }


def regulator_schedule(designs: dict) -> dict:
    """The regulator per operating region (Caballero et al. 2004, sec. 10), plain data.

    Numeric operating points [trunk motor rad] are sorted and the region bounds are the
    midpoints between neighbours (the outer regions extend to -inf and +inf). Labels cannot
    be ordered: their bounds are None unless there is a single region. ``switching``
    (:func:`schedule_switching`) is what the outer loop runs: regions by distance from the
    trunk centre.
    """
    points = list(designs)
    numeric = all(is_number(p) for p in points)
    if numeric:
        points = sorted(points, key=float)
    regions = []
    for i, point in enumerate(points):
        d = designs[point]
        if numeric or len(points) == 1:
            lower = -math.inf if i == 0 else 0.5 * (float(points[i - 1]) + float(point))
            upper = (
                math.inf if i == len(points) - 1 else 0.5 * (float(point) + float(points[i + 1]))
            )
        else:
            lower = upper = None
        r = d.discrete
        regions.append(
            {
                "name": d.label,
                "operating_point_motor_rad": float(point) if is_number(point) else None,
                "lower_motor_rad": lower,
                "upper_motor_rad": upper,
                "sample_period_s": float(r.sample_period_s),
                "discretization": r.method,
                "regulator_output": "speed",
                "error_sign": int(pm.ERROR_SIGN),
                "A": r.A.tolist(),
                "B": r.B.tolist(),
                "C": r.C.tolist(),
                "D": float(r.D),
                "K": r.K.tolist(),
                "integrator_gain": float(r.integrator_gain),
                "continuous_position_controller": _num_den(d.controller),
            }
        )
    return {"switching": schedule_switching(points), "regions": regions}


_SCHEDULE_HEADER = """\
# Regulator schedule designed from measured frequency responses
# (Caballero et al. 2004, secs. 7.1-7.2 and 10; docs/measured_design.md).
# One region per operating point [trunk motor angle, motor rad]; bounds are midpoints.
# switching: what the outer loop runs (ZmpHinfController, N regions): regions ordered by the
# distance of the trunk set point from the SMART centre, a hysteresis band on each boundary
# (null when the points are labels or two lie at one distance from the centre).
# Per region, sampled speed regulator (eq. 17), e = zmp - zmp_ref [normalised ZMP]:
#   x[k+1] = A x[k] + B e[k],  v[k] = C x[k] + D e[k]  [trunk motor speed set point, motor rad/s]
# continuous_position_controller: C(s) num/den, e -> trunk motor angle set point [motor rad].
"""
