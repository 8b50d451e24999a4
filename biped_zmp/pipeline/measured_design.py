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

import dataclasses
import math
import os
import re
import shutil
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import control as ct
import numpy as np
import yaml

from biped_zmp.control.discrete_regulator import (
    DISCRETIZATIONS,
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
    OuterLoopScaling,
    PerformanceWeightParameters,
)
from biped_zmp.paper import equations as pm
from biped_zmp.report.figures import save_figure
from biped_zmp.sysid.frd_csv import MIN_FREQUENCIES, operating_point_label, read_frd_csv
from biped_zmp.sysid.nominal_fit import (
    NominalFit,
    fit_denominator,
    fit_lag_group_delay,
    fit_rigid_numerator,
)
from biped_zmp.util.jsonio import write_json
from biped_zmp.util.validation import (
    check_choice,
    check_int,
    check_number,
    check_positive,
    fail,
    is_number,
    require,
)

__all__ = ["NOMINAL_FORMS", "MARGINALS", "COVER_ORDER_AUTO", "DesignWeights", "DesignConfig",
           "load_design_config", "MeasuredDesign", "check_config_against_data",
           "design_from_families", "design_operating_points", "regulator_schedule",
           "write_design_outputs", "run_measured_design"]

#: ``DesignConfig.nominal``: eq. 9's rigid numerator over its four far poles, or the rigid
#: numerator over a fitted (Levy/Sanathanan-Koerner) denominator of ``denominator_order``.
NOMINAL_FORMS = ("rigid", "general")
#: ``DesignConfig.marginal``: how the BST treats the kept slow poles. "auto" is the chain's
#: "factor" (eq. 16 keeps the integrator as a factor), or "split" when the synthesised
#: controller's relative degree is too low for it (a cover that stays small above the data).
MARGINALS = ("auto", "factor", "split")
#: ``DesignConfig.cover_order`` value that scans the orders (:func:`_auto_cover`).
COVER_ORDER_AUTO = "auto"
#: Where ``DesignConfig.uncertainty_above_data`` applies: these multiples of the highest
#: measured frequency.
ABOVE_DATA_FACTORS = (2.0, 4.0, 8.0, 16.0)
#: An "auto" cover is the lowest order whose mean excess over the data envelope is within
#: this many dB of the tightest order scanned.
AUTO_COVER_TOLERANCE_DB = 1.0


# ------------------------------------------------------------------------------ config
@dataclass(frozen=True)
class DesignWeights:
    """Weights and scaling of the mixed-sensitivity problem (eqs. 11-13); the paper's by default.

    W_G is not here: it is the cover of the data (eq. 10's construction).
    """

    peak_sensitivity: float = pm.M_T
    """M_t [-]: allowed |S| at high frequency; W_P(inf) = 1/M_t (eq. 13)."""
    steady_state_error: float = pm.A_T
    """A_t [-]: allowed |S(0)|; W_P(0) = 1/A_t (eq. 13)."""
    bandwidth_rad_s: float = pm.W_B_RAD_S
    """w_b [rad/s]: closed-loop bandwidth of W_P (eq. 13)."""
    w_u: float = pm.W_U
    """W_u [-]: control weight on C S in scaled units (eq. 12)."""
    w_u_rolloff_rad_s: float | None = None
    """None (eq. 12's constant W_u) or w_r [rad/s]: W_u(s) = w_u (1 + s/w_r), which makes the
    controller roll off above w_r; realised by designing on G F, F = w_r/(s + w_r), and
    running C = F C_design (the roll-off pole is one of the controller's states)."""
    du_motor: float = pm.DU_MOTOR
    """Du [motor rad]: trunk motor excursion that maps to 1 scaled unit (eq. 11)."""
    de_zmp: float = pm.DE_ZMP
    """De [normalised ZMP]: ZMP error that maps to 1 scaled unit (eq. 11)."""

    def __post_init__(self):
        for name in ("peak_sensitivity", "steady_state_error", "bandwidth_rad_s", "w_u",
                     "du_motor", "de_zmp"):
            check_positive(f"DesignWeights.{name}", getattr(self, name))
        if self.w_u_rolloff_rad_s is not None:
            check_positive("DesignWeights.w_u_rolloff_rad_s", self.w_u_rolloff_rad_s,
                           unit="rad/s (or null)")

    @property
    def performance(self) -> PerformanceWeightParameters:
        """The W_P parameters (eq. 13's form)."""
        return PerformanceWeightParameters(self.peak_sensitivity, self.steady_state_error,
                                           self.bandwidth_rad_s)

    @property
    def scaling(self) -> OuterLoopScaling:
        """Du and De (eq. 11)."""
        return OuterLoopScaling(self.du_motor, self.de_zmp)

    def rolloff_filter(self) -> ct.StateSpace | None:
        """F(s) = w_r/(s + w_r), or None without a roll-off."""
        if self.w_u_rolloff_rad_s is None:
            return None
        w_r = float(self.w_u_rolloff_rad_s)
        return ct.ss(ct.tf([w_r], [1.0, w_r]))


@dataclass(frozen=True)
class DesignConfig:
    """The choices of :func:`design_from_families`, validated on construction.

    Every field has the paper's value (or the package's chain default) unless noted; the
    YAML file of :func:`load_design_config` has the same keys.
    """

    band_rad_s: tuple = (0.1, 30.0)
    """(low, high) [rad/s]: the band of the nominal fit (sec. 7.1: 0.1-30 rad/s)."""
    rigid_corner_rad_s: float | None = 4 * math.pi
    """Roll-off corner of the fit's weights [rad/s] (None: none); see
    :func:`biped_zmp.sysid.nominal_fit.fit_rigid_numerator`."""
    nominal: str = "rigid"
    """One of :data:`NOMINAL_FORMS`."""
    denominator_order: int = 4
    """Order of the fitted denominator with ``nominal = "general"`` (>= 2)."""
    cover_order: int | str = 4
    """Order of W_G (eq. 10: 4), or "auto" (the lowest order that is as tight as the best)."""
    max_cover_order: int = 8
    """Highest order an "auto" cover scans."""
    uncertainty_above_data: float | None = None
    """None: W_G bounds the data only and sb10yd extrapolates it beyond them (the paper's
    construction). A level u [-] (1 = 100 %): W_G must also reach u at
    :data:`ABOVE_DATA_FACTORS` times the highest measured frequency, which keeps the loop's
    crossover inside the measured band."""
    gamma_margin: float = chain.GAMMA_MARGIN
    """Synthesis at ``gamma_margin * gamma_opt`` (>= 1)."""
    gamma_level: float | None = None
    """Synthesis at this level instead (skips the gamma search)."""
    reduced_order: int = chain.REDUCED_ORDER
    """Order of the regulator that runs (eq. 16: 6), the roll-off pole included."""
    keep_poles_above: float = chain.KEEP_POLES_ABOVE
    """BST stability boundary [rad/s]: slower controller poles are kept exactly."""
    marginal: str = "auto"
    """One of :data:`MARGINALS`."""
    sample_period_s: float = pm.SAMPLE_PERIOD_S
    """Period of the sampled regulator [s] (sec. 8: 0.9 ms)."""
    discretization: str = "tustin"
    """"tustin" or "zoh"."""
    weights: DesignWeights = field(default_factory=DesignWeights)
    """W_P, W_u and Du/De."""

    def __post_init__(self):
        n = "DesignConfig."
        band = self.band_rad_s
        ok = (isinstance(band, (tuple, list)) and len(band) == 2 and all(is_number(b) for b in band)
              and all(math.isfinite(b) for b in band) and 0 < band[0] < band[1])
        require(ok, n + "band_rad_s", "two finite numbers [low, high] with 0 < low < high rad/s",
                band)
        object.__setattr__(self, "band_rad_s", (float(band[0]), float(band[1])))
        if self.rigid_corner_rad_s is not None:
            check_positive(n + "rigid_corner_rad_s", self.rigid_corner_rad_s, unit="rad/s")
        check_choice(n + "nominal", self.nominal, NOMINAL_FORMS)
        check_int(n + "denominator_order", self.denominator_order, 2, 12)
        if self.cover_order != COVER_ORDER_AUTO:
            check_int(n + "cover_order", self.cover_order, 1, 12,
                      allowed="an integer in [1, 12] or 'auto'")
        check_int(n + "max_cover_order", self.max_cover_order, 1, 12)
        if self.uncertainty_above_data is not None:
            check_positive(n + "uncertainty_above_data", self.uncertainty_above_data,
                           unit="(relative, or null)")
        check_number(n + "gamma_margin", self.gamma_margin, 1.0, 10.0)
        if self.gamma_level is not None:
            check_positive(n + "gamma_level", self.gamma_level)
        check_int(n + "reduced_order", self.reduced_order,
                  2 if self.weights.w_u_rolloff_rad_s is not None else 1, 30)
        check_number(n + "keep_poles_above", self.keep_poles_above, hi=0.0, unit="rad/s")
        check_choice(n + "marginal", self.marginal, MARGINALS)
        check_number(n + "sample_period_s", self.sample_period_s, 0.0, 1.0, lo_open=True,
                     unit="s")
        check_choice(n + "discretization", self.discretization, DISCRETIZATIONS)
        if not isinstance(self.weights, DesignWeights):
            fail(n + "weights", "a DesignWeights (a mapping in YAML)", self.weights)

    @classmethod
    def from_mapping(cls, raw, source: str = "config") -> DesignConfig:
        """Build from a mapping (parsed YAML); unknown keys name ``source`` and the key."""
        if raw is None:
            raw = {}
        if not isinstance(raw, dict):
            fail(f"{source}: the top level", "a mapping of DesignConfig fields", raw)
        raw = dict(raw)
        _check_keys(raw, cls, f"{source}: DesignConfig")
        weights = raw.pop("weights", None)
        if weights is not None:
            if not isinstance(weights, dict):
                fail(f"{source}: DesignConfig.weights", "a mapping of DesignWeights fields",
                     weights)
            _check_keys(weights, DesignWeights, f"{source}: DesignWeights")
            raw["weights"] = _with_source(DesignWeights, weights, source)
        if isinstance(raw.get("band_rad_s"), list):
            raw["band_rad_s"] = tuple(raw["band_rad_s"])
        return _with_source(cls, raw, source)


def _check_keys(raw: dict, cls, where: str) -> None:
    names = [f.name for f in dataclasses.fields(cls)]
    for key in raw:
        if key not in names:
            fail(f"{where} field", f"one of {', '.join(names)}", key)


def _with_source(cls, raw: dict, source: str):
    try:
        return cls(**raw)
    except ValueError as error:
        raise ValueError(f"{source}: {error}") from None


class _Yaml12Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads YAML 1.2 floats such as ``5e-3`` and ``1e3``
    (YAML 1.1, PyYAML's default, wants a dot and a signed exponent)."""


_Yaml12Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?$"),
    list("-+0123456789."))


def load_design_config(path) -> DesignConfig:
    """A :class:`DesignConfig` from a YAML file (keys as the fields; ``weights`` a mapping).

    Raises
    ------
    ValueError
        Not a file, not YAML, an unknown key, or a value outside its range (the message
        names the file and the field).
    """
    path = Path(path)
    if not path.is_file():
        fail("design config file", "an existing YAML file", str(path))
    try:
        raw = yaml.load(path.read_text(), Loader=_Yaml12Loader)  # noqa: S506 (safe loader)
    except yaml.YAMLError as error:
        raise ValueError(f"{path}: not valid YAML: {' '.join(str(error).split())}") from None
    return DesignConfig.from_mapping(raw, str(path))


# ------------------------------------------------------------------------------ checks
def _text(value) -> str:
    """A number as ``%g``, a label as it is (amplitudes and operating points)."""
    return operating_point_label(value)


def _grid(families: dict, where: str) -> np.ndarray:
    if not isinstance(families, dict) or not families:
        fail(f"{where}families", "an operating point with at least one measured family "
             "(amplitude -> FRD)", families)
    grids = [frd_response(f)[0] for f in families.values()]
    omega = grids[0]
    for amplitude, w in zip(families, grids):
        if w.shape != omega.shape or not np.allclose(w, omega, rtol=1e-9, atol=0.0):
            fail(f"{where}frequencies of amplitude {amplitude}",
                 f"the grid of the first family ({omega.size} frequencies)", f"{w.size} "
                 "frequencies")
    return omega


def _band_mask(omega, band) -> np.ndarray:
    return (omega >= band[0] * (1 - 1e-12)) & (omega <= band[1] * (1 + 1e-12))


def check_config_against_data(config: DesignConfig, families: dict, *, where: str = "") -> dict:
    """Check the band and the orders against the measured grid before anything is computed.

    Returns ``{"omega", "n_band"}``. ``where`` prefixes the messages (file, operating point).

    Raises
    ------
    ValueError
        A band with fewer than :data:`~biped_zmp.sysid.frd_csv.MIN_FREQUENCIES` measured
        frequencies (or none: a band outside the data), a cover order of at least the
        number of frequencies, a denominator order above the points in the band.
    """
    omega = _grid(families, where)
    n_band = int(_band_mask(omega, config.band_rad_s).sum())
    if n_band < MIN_FREQUENCIES:
        held = "none: the band is outside the data" if n_band == 0 else f"it holds {n_band}"
        fail(f"{where}DesignConfig.band_rad_s",
             f"a band holding at least {MIN_FREQUENCIES} of the {omega.size} measured "
             f"frequencies in [{omega[0]:g}, {omega[-1]:g}] rad/s ({held})",
             list(config.band_rad_s))
    if config.cover_order != COVER_ORDER_AUTO:
        check_int(f"{where}DesignConfig.cover_order", config.cover_order, 1, omega.size - 1,
                  allowed=f"an integer in [1, {omega.size - 1}] (the number of measured "
                          "frequencies - 1) or 'auto'")
    if config.nominal == "general":
        check_int(f"{where}DesignConfig.denominator_order", config.denominator_order, 2, n_band,
                  allowed=f"an integer in [2, {n_band}] (the measured frequencies in the band)")
    return {"omega": omega, "n_band": n_band}


# ------------------------------------------------------------------------------ the steps
def _fit_nominal(families: dict, config: DesignConfig, where: str) -> NominalFit:
    """Eq. 9's procedure (as :func:`biped_zmp.sysid.nominal_fit.fit_nominal_model`) on the band."""
    fit_kw = dict(band_rad_s=config.band_rad_s, rigid_corner_rad_s=config.rigid_corner_rad_s)
    try:
        rigid0 = fit_rigid_numerator(families, **fit_kw)
        levy = None
        if config.nominal == "general":
            levy = fit_denominator(families, rigid0, order=config.denominator_order,
                                   band_rad_s=config.band_rad_s)
            poles = np.roots(levy)
            if not (np.all(np.isfinite(levy)) and np.all(poles.real < 0)):
                fail(f"{where}DesignConfig.nominal", "data whose fitted denominator of order "
                     f"{config.denominator_order} is stable (poles "
                     f"{np.round(np.sort_complex(poles), 4).tolist()}); use 'rigid' or another "
                     "denominator_order", config.nominal)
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
    return NominalFit(rigid=rigid, numerator=num, denominator=np.asarray(den, float),
                      model=model, denominator_source=source, lag_group_delay_s=delay,
                      fitted_denominator=levy, rigid_without_lag=rigid0)


def _conservatism_db(cover: UncertaintyCover) -> float:
    """Mean excess of |W_G| over the data envelope [dB] (floored like the fit's target)."""
    floor = 1e-3 * float(cover.bound.max())
    return float(np.mean(20 * np.log10(cover.weight_magnitude / np.maximum(cover.bound, floor))))


def _cover_weights(cover: UncertaintyCover, config: DesignConfig) -> MixedSensitivityWeights:
    return MixedSensitivityWeights(w_g=cover.weight,
                                   w_p=config.weights.performance.transfer_function(),
                                   w_u=config.weights.w_u)


def _cover_of_order(families, model, order: int, config: DesignConfig) -> UncertaintyCover:
    """:func:`uncertainty_cover`, refitted to also reach ``uncertainty_above_data`` above the
    data when that is set (the data points stay the ones it must bound)."""
    cover = uncertainty_cover(families, model, order=order)
    level = config.uncertainty_above_data
    if level is None:
        return cover
    extra = cover.omega[-1] * np.asarray(ABOVE_DATA_FACTORS)
    weight, info = fit_magnitude_weight(np.concatenate([cover.omega, extra]),
                                        np.concatenate([cover.bound,
                                                        np.full(extra.size, float(level))]),
                                        order)
    info.update(above_data_rad_s=extra.tolist(), above_data_level=float(level))
    return UncertaintyCover(weight=weight, omega=cover.omega, deviations=cover.deviations,
                            bound=cover.bound, info=info)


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
        fail(f"{where}DesignConfig.reduced_order", "an order below the synthesised "
             f"controller's {fixed + config.cover_order} states ({fixed} of the plant, W_P and "
             f"roll-off, {config.cover_order} of W_G), or cover_order >= {lowest}",
             config.reduced_order)
    if config.cover_order != COVER_ORDER_AUTO:
        try:
            cover = _cover_of_order(families, model, int(config.cover_order), config)
            return cover, _cover_weights(cover, config), []
        except (RuntimeError, ValueError) as error:
            fail(f"{where}DesignConfig.cover_order",
                 "an order whose cover is stable, minimum phase and biproper, or 'auto' ("
                 + " ".join(str(error).split()) + ")", config.cover_order)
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
        fail(f"{where}DesignConfig.cover_order", f"an order in [{lowest}, max_cover_order] "
             "whose cover is stable, minimum phase and biproper (none was)", COVER_ORDER_AUTO)
    best = min(excess for _, excess, _, _ in found)
    order, _, cover, weights = next(f for f in found if f[1] <= best + AUTO_COVER_TOLERANCE_DB)
    return cover, weights, scan


def _scaled_plant(model, config: DesignConfig) -> ct.StateSpace:
    """G_Pe = (Du/De) G_P (eq. 11), times the roll-off filter F if any."""
    plant = ct.ss(config.weights.scaling.gain * model)
    f = config.weights.rolloff_filter()
    if f is not None:
        plant = plant * f
    return ct.ss(plant.A, plant.B, plant.C, plant.D, inputs=["trunk_motor_angle_scaled"],
                 outputs=["zmp_scaled"], name="G_Pe_measured")


def _synthesize(plant, weights, config: DesignConfig, where: str):
    """:func:`biped_zmp.design.chain.design_regulator`; returns (design, marginal used)."""
    order = _bst_order(config)
    kw = dict(gamma_margin=config.gamma_margin, gamma_level=config.gamma_level, order=order,
              keep_poles_above=config.keep_poles_above)
    tries = ("factor", "split") if config.marginal == "auto" else (config.marginal,)
    for k, marginal in enumerate(tries):
        try:
            return chain.design_regulator(plant, weights, marginal=marginal, **kw), marginal
        except ValueError as error:  # the BST's order or marginal limits
            if k + 1 < len(tries):
                continue
            raise ValueError(f"{where}DesignConfig.reduced_order = {config.reduced_order} with "
                             f"marginal = {marginal!r}: " + " ".join(str(error).split())) from None
        except RuntimeError as error:
            raise RuntimeError(f"{where}synthesis failed: " + " ".join(str(error).split())
                               ) from None


def _unscaled(controller, config: DesignConfig, name: str) -> ct.StateSpace:
    """The controller on the unscaled plant: (Du/De) C, times the roll-off filter F if any."""
    c = unscaled_controller(controller, config.weights.scaling)
    f = config.weights.rolloff_filter()
    if f is not None:
        c = f * c
    return ct.ss(c.A, c.B, c.C, c.D, inputs=["zmp_error"], outputs=["trunk_motor_angle"],
                 name=name)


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
    return {"A": np.asarray(sys.A).tolist(), "B": np.asarray(sys.B).tolist(),
            "C": np.asarray(sys.C).tolist(), "D": np.asarray(sys.D).tolist()}


def _num_den(sys) -> dict:
    tf = ct.tf(sys)
    return {"num": np.atleast_1d(np.asarray(tf.num[0][0], float)).tolist(),
            "den": np.atleast_1d(np.asarray(tf.den[0][0], float)).tolist()}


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
            "data": {"amplitudes_motor_rad": self.amplitudes, "n_frequencies": int(omega.size),
                     "frequency_range_rad_s": [float(omega[0]), float(omega[-1])],
                     "fit_band_rad_s": list(cfg.band_rad_s),
                     "points_in_band_per_family": int(_band_mask(omega, cfg.band_rad_s).sum())},
            "nominal": {
                "form": cfg.nominal, "denominator_source": n.denominator_source,
                "c3": n.c3, "c0": n.c0,
                "c3_normalised": n.rigid.c3_normalised, "c0_normalised": n.rigid.c0_normalised,
                "numerator": n.numerator.tolist(), "denominator": n.denominator.tolist(),
                "rhp_zero_rad_s": n.rhp_zero_rad_s,
                "dc_gain": -n.rigid.c0_normalised,
                "poles": _complex_list(np.roots(n.denominator)),
                "weighted_rms_relative_error": n.rigid.weighted_rms_relative_error,
                "points_used": n.rigid.n_points,
                "lag_group_delay_s": n.lag_group_delay_s,
                "relative_to_eq9": {"c3": n.c3 / eq9_c3 - 1.0, "c0": n.c0 / eq9_c0 - 1.0}},
            "cover": {
                "order": int(self.cover.info["order"]), **_num_den(self.cover.weight),
                "bounds_all_points": self.cover.covers(),
                "min_ratio_to_data": float(self.cover.info["min_ratio"]),
                "stable": self.cover.info["stable"],
                "minimum_phase": self.cover.info["minimum_phase"],
                "dc_gain": float(abs(np.squeeze(ct.evalfr(self.cover.weight, 0)))),
                "largest_deviation": float(self.cover.bound.max()),
                "above_data_level": cfg.uncertainty_above_data,
                "hf_gain": float(abs(np.squeeze(ct.evalfr(self.cover.weight, 1e6)))),
                "mean_excess_db": _conservatism_db(self.cover),
                "order_scan": self.cover_scan},
            "weights": {"w_p": _num_den(self.weights.w_p),
                        **{k: getattr(cfg.weights, k) for k in
                           ("peak_sensitivity", "steady_state_error", "bandwidth_rad_s", "w_u",
                            "w_u_rolloff_rad_s", "du_motor", "de_zmp")},
                        "du_over_de": du_over_de},
            "synthesis": {
                "gamma_optimal": self.regulator.gamma_optimal, "gamma": self.regulator.gamma,
                "gamma_margin": cfg.gamma_margin, "full_order": self.regulator.full.order,
                "full_costs": dict(zip(("w_g_t", "w_p_s", "w_u_c_s"), summary["full_peaks"]),
                                   stacked=summary["full_cost"]),
                "reduced_costs": dict(zip(("w_g_t", "w_p_s", "w_u_c_s"),
                                          summary["reduced_peaks"]),
                                      stacked=summary["reduced_cost"]),
                "reduced_stable": summary["reduced_stable"],
                "bst_order": self.regulator.reduction.order,
                "bst_error_bound": summary["bst_error_bound"], "bst_marginal": self.marginal,
                "bst_alpha": summary["bst_alpha"],
                "bst_hankel_singular_values":
                    self.regulator.reduction.hankel_singular_values.tolist()},
            "small_gain": {"reduced": sg, "full": self.small_gain_full.to_dict()},
            "member_loops": {str(k): {kk: v for kk, v in m.items() if kk not in ("omega", "L")}
                             for k, m in self.member_loops.items()},
            "controller": {
                "order": int(self.controller.nstates),
                "error": "zmp - zmp_ref [normalised ZMP]",
                "output": "trunk motor angle set point [motor rad]",
                "continuous": {**_num_den(self.controller), **_matrices(self.controller),
                               "zeros": _complex_list(zeros), "poles": _complex_list(poles),
                               "gain": gain, "gain_scaled": gain / du_over_de},
                "discrete": {"method": cfg.discretization,
                             "sample_period_s": cfg.sample_period_s,
                             **_num_den(self.discrete_position),
                             **_matrices(self.discrete_position)},
                "discrete_speed_regulator": {
                    "method": self.discrete.method,
                    "sample_period_s": self.discrete.sample_period_s,
                    "A": self.discrete.A.tolist(), "B": self.discrete.B.tolist(),
                    "C": self.discrete.C.tolist(), "D": self.discrete.D,
                    "K": self.discrete.K.tolist(),
                    "integrator_gain": self.discrete.integrator_gain},
                "full_order": int(self.full_controller.nstates)},
            "discrete_loop": {"spectral_radius": self.discrete_loop_spectral_radius,
                              "stable": self.discrete_loop_spectral_radius < 1.0},
            "loop": {"crossover_rad_s": self.crossover_rad_s,
                     "crossover_above_data": bool(self.crossover_rad_s > omega[-1])},
            "warnings": list(self.warnings),
        }


def design_from_families(families: dict, config: DesignConfig | None = None, *,
                         operating_point=None, source: str | None = None) -> MeasuredDesign:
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
        cover, weights, scan = _cover(families, nominal.model, config, checked["omega"].size,
                                      where)
        regulator, marginal = _synthesize(_scaled_plant(nominal.model, config), weights, config,
                                          where)
        controller = _unscaled(regulator.reduced_scaled, config, "C_red_measured")
        full = _unscaled(regulator.full.controller, config, "C_full_measured")
        small_gain = small_gain_test(nominal.model, controller, cover.weight,
                                     names=("reduced", label or "G_P", "W_G cover"))
        small_gain_full = small_gain_test(nominal.model, full, cover.weight,
                                          names=("full", label or "G_P", "W_G cover"))
        loops = member_loop_analysis({f"A = {_text(a)} motor rad": f for a, f in families.items()},
                                     nominal.model, controller)
        try:
            discrete = discretize_regulator(controller, config.sample_period_s,
                                            config.discretization, "position",
                                            name=f"{where}regulator")
        except ValueError as error:
            raise ValueError(" ".join(str(error).split())) from None
        discrete_position = ct.sample_system(controller, config.sample_period_s,
                                             method=config.discretization)
        radius = _discrete_loop_radius(nominal.model, discrete_position, config.sample_period_s)
    notes = [f"{w.category.__name__}: {' '.join(str(w.message).split())}" for w in caught
             if not issubclass(w.category, DeprecationWarning)]
    crossover = _crossover_rad_s(nominal.model, controller)
    w_max = float(checked["omega"][-1])
    if crossover > w_max:
        notes.append(f"the loop gain crosses 1 at {crossover:.3g} rad/s, above the highest "
                     f"measured frequency {w_max:.3g} rad/s: there the design rests on the "
                     "cover's extrapolation (DesignConfig.uncertainty_above_data, or data at "
                     "higher frequencies, bound it)")
    if not small_gain.nominal_stable:
        notes.append("the reduced regulator does not stabilise the fitted G_P: raise "
                     "DesignConfig.reduced_order")
    return MeasuredDesign(operating_point=operating_point, config=config, families=families,
                          nominal=nominal, cover=cover, cover_scan=scan, weights=weights,
                          regulator=regulator, marginal=marginal, controller=controller,
                          full_controller=full, small_gain=small_gain,
                          small_gain_full=small_gain_full, member_loops=loops,
                          discrete=discrete, discrete_position=discrete_position,
                          discrete_loop_spectral_radius=radius, crossover_rad_s=crossover,
                          warnings=tuple(dict.fromkeys(notes)))


def design_operating_points(families_by_point: dict, config: DesignConfig | None = None, *,
                            source: str | None = None, progress=None) -> dict:
    """:func:`design_from_families` for every operating point; ``{point: MeasuredDesign}``."""
    if not families_by_point:
        fail(f"{source + ': ' if source else ''}operating points",
             "at least one operating point with data", families_by_point)
    out = {}
    for point, families in families_by_point.items():
        out[point] = design_from_families(families, config, operating_point=point,
                                          source=source)
        if progress is not None:
            d = out[point]
            progress(f"operating point {d.label}: c3 = {d.nominal.c3:.4g}, c0 = "
                     f"{d.nominal.c0:.4g}, gamma = {d.regulator.gamma:.4g}, ||W_G T|| = "
                     f"{d.small_gain.peak:.3f}")
    return out


# ------------------------------------------------------------------------------ schedule
def regulator_schedule(designs: dict) -> dict:
    """The regulator per operating region (Caballero et al. 2004, sec. 10), plain data.

    Numeric operating points [trunk motor rad] are sorted and the region bounds are the
    midpoints between neighbours (the outer regions extend to -inf and +inf). Labels cannot
    be ordered: their bounds are None unless there is a single region.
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
            upper = math.inf if i == len(points) - 1 else 0.5 * (float(point) + float(points[i + 1]))
        else:
            lower = upper = None
        r = d.discrete
        regions.append({
            "name": d.label,
            "operating_point_motor_rad": float(point) if is_number(point) else None,
            "lower_motor_rad": lower, "upper_motor_rad": upper,
            "sample_period_s": float(r.sample_period_s), "discretization": r.method,
            "regulator_output": "speed", "error_sign": int(pm.ERROR_SIGN),
            "A": r.A.tolist(), "B": r.B.tolist(), "C": r.C.tolist(), "D": float(r.D),
            "K": r.K.tolist(), "integrator_gain": float(r.integrator_gain),
            "continuous_position_controller": _num_den(d.controller)})
    return {"regions": regions}


_SCHEDULE_HEADER = """\
# Regulator schedule designed from measured frequency responses
# (Caballero et al. 2004, secs. 7.1-7.2 and 10; docs/measured_design.md).
# One region per operating point [trunk motor angle, motor rad]; bounds are midpoints.
# Per region, sampled speed regulator (eq. 17), e = zmp - zmp_ref [normalised ZMP]:
#   x[k+1] = A x[k] + B e[k],  v[k] = C x[k] + D e[k]  [trunk motor speed set point, motor rad/s]
# continuous_position_controller: C(s) num/den, e -> trunk motor angle set point [motor rad].
"""


# ------------------------------------------------------------------------------ figures
def _slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", label).strip("_") or "point"


def _resp(sys, omega) -> np.ndarray:
    return np.asarray(ct.frequency_response(sys, omega).complex).reshape(-1)


def _dense(omega) -> np.ndarray:
    return np.logspace(math.log10(omega[0]) - 0.3, math.log10(omega[-1]) + 0.3, 400)


def _new_figure(rows: int, figsize):
    from matplotlib.figure import Figure  # heavy, only for the figures

    fig = Figure(figsize=figsize)
    axes = fig.subplots(rows, 1, sharex=rows > 1, squeeze=False)[:, 0]
    return fig, axes


def _phase_deg(x) -> np.ndarray:
    """Unwrapped phase [deg], shifted to start within (-180, 180]."""
    deg = np.degrees(np.unwrap(np.angle(x)))
    return deg - 360.0 * np.round(deg[0] / 360.0) if deg.size else deg


def _plot_fit(d: MeasuredDesign, out_dir, stem: str) -> list:
    omega = frd_response(next(iter(d.families.values())))[0]
    wd = _dense(omega)
    fig, (ax_m, ax_p) = _new_figure(2, (8, 7))
    for k, (a, frd) in enumerate(d.families.items()):
        w, g = frd_response(frd)
        ax_m.semilogx(w, 20 * np.log10(np.abs(g)), "o", ms=4, color=f"C{k}",
                      label=f"measured, A = {_text(a)} motor rad")
        ax_p.semilogx(w, _phase_deg(g), "o", ms=4, color=f"C{k}")
    fit = _resp(d.nominal.model, wd)
    eq9 = _resp(pm.plant_gp(), wd)
    ax_m.semilogx(wd, 20 * np.log10(np.abs(fit)), "k", lw=2,
                  label=f"fitted G_P ({d.config.nominal}), zero {d.nominal.rhp_zero_rad_s:.3g} rad/s")
    ax_m.semilogx(wd, 20 * np.log10(np.abs(eq9)), "k--", lw=1, label="eq. 9 (reference)")
    ax_p.semilogx(wd, _phase_deg(fit), "k", lw=2)
    ax_p.semilogx(wd, _phase_deg(eq9), "k--", lw=1)
    for ax in (ax_m, ax_p):
        ax.axvspan(*d.config.band_rad_s, color="0.93", zorder=0)
        ax.grid(True, which="both", alpha=0.3)
    ax_m.set_ylabel("|G| [dB] (normalised ZMP per motor rad)")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [rad/s] (shaded: fit band)")
    ax_m.legend(fontsize=7)
    fig.suptitle(f"Measured families and the fitted nominal model at operating point {d.label}\n"
                 "(cf. Caballero et al. 2004, Figs. 13-14)")
    return save_figure(fig, out_dir, stem)


def _plot_cover(d: MeasuredDesign, out_dir, stem: str) -> list:
    c = d.cover
    above = c.info.get("above_data_rad_s")
    wd = _dense(c.omega if above is None else np.concatenate([c.omega, above]))
    fig, (ax,) = _new_figure(1, (8, 5))
    for k, (a, dev) in enumerate(zip(d.families, c.deviations)):
        ax.loglog(c.omega, np.maximum(dev, 1e-12), "o", ms=4, color=f"C{k}",
                  label=f"|G_i/G_P - 1|, A = {_text(a)} motor rad")
    if above is not None:
        ax.loglog(above, [c.info["above_data_level"]] * len(above), "k^", ms=6,
                  label="required above the data (uncertainty_above_data)")
    ax.loglog(wd, np.abs(_resp(c.weight, wd)), "C3", lw=2,
              label=f"|W_G| cover, order {c.info['order']} "
                    f"({'bounds' if c.covers() else 'misses'} every point)")
    ax.loglog(wd, np.abs(_resp(pm.uncertainty_weight_wg(), wd)), "k--", lw=1,
              label="|W_G| eq. 10 (reference)")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("relative deviation, weight magnitude [-]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"Multiplicative uncertainty of the families and its cover W_G, operating point "
                 f"{d.label}\n(cf. Caballero et al. 2004, Fig. 15)", fontsize=10)
    return save_figure(fig, out_dir, stem)


def _plot_controller(d: MeasuredDesign, out_dir, stem: str) -> list:
    wd = np.logspace(-2, 3, 500)
    fig, (ax_m, ax_p) = _new_figure(2, (8, 7))
    for sys, style, label in ((d.full_controller, "-", f"full, order {d.full_controller.nstates}"),
                              (d.controller, "--", f"reduced (BST), order {d.controller.nstates}"),
                              (chain.paper_regulator("eq16"), ":", "eq. 16 (reference)")):
        c = _resp(sys, wd)
        ax_m.semilogx(wd, 20 * np.log10(np.abs(c)), style, label=label)
        ax_p.semilogx(wd, _phase_deg(c), style)
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    ax_m.set_ylabel("|C| [dB] (motor rad per normalised ZMP)")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    ax_m.legend(fontsize=7)
    fig.suptitle(f"Full against reduced regulator at operating point {d.label}\n"
                 "(cf. Caballero et al. 2004, Fig. 18)")
    return save_figure(fig, out_dir, stem)


def _plot_nyquist(d: MeasuredDesign, out_dir, stem: str, zoom: float = 3.0) -> list:
    omega = frd_response(next(iter(d.families.values())))[0]
    wd = _dense(omega)
    fig, (ax,) = _new_figure(1, (6.5, 6.5))
    nominal = pm.ERROR_SIGN * _resp(d.nominal.model, wd) * _resp(d.controller, wd)
    ax.plot(nominal.real, nominal.imag, "k", lw=1.2, label="fitted G_P")
    for k, (name, loop) in enumerate(d.member_loops.items()):
        ax.plot(loop["L"].real, loop["L"].imag, "o-", ms=3.5, lw=0.8, color=f"C{k}",
                label=f"{name} (|1 + L| >= {loop['min_distance_to_minus_one']:.2f})")
    th = np.linspace(0, 2 * np.pi, 200)
    ax.plot([-1], [0], "r+", ms=14, mew=2)
    ax.plot(-1 + 0.5 * np.cos(th), 0.5 * np.sin(th), "r:", lw=0.6, label="|1 + L| = 0.5")
    ax.set_xlim(-zoom, zoom)
    ax.set_ylim(-zoom, zoom)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L(jw) [-]")
    ax.set_ylabel("Im L(jw) [-]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title(f"Loop L = -G_i C_red for each measured family, operating point {d.label}\n"
                 f"||W_G T|| = {d.small_gain.peak:.3f} (cf. Caballero et al. 2004, Fig. 19)",
                 fontsize=10)
    return save_figure(fig, out_dir, stem)


def _figures(d: MeasuredDesign, out_dir) -> list:
    slug = _slug(d.label)
    return (_plot_fit(d, out_dir, f"fig13_14_fit_{slug}")
            + _plot_cover(d, out_dir, f"fig15_cover_{slug}")
            + _plot_controller(d, out_dir, f"fig18_controller_{slug}")
            + _plot_nyquist(d, out_dir, f"fig19_nyquist_{slug}"))


# ------------------------------------------------------------------------------ outputs
def _markdown(designs: dict, source: str | None) -> str:
    lines = ["# Regulator design from measured frequency responses", "",
             f"Data: `{source or 'families given in memory'}`, {len(designs)} operating "
             "point(s). Method: Caballero et al. 2004, secs. 7.1-7.2 and 10 "
             "(`docs/measured_design.md`). Error e = zmp - zmp_ref (normalised ZMP).", ""]
    for d in designs.values():
        j = d.to_dict()
        nom, cov, syn, sg = j["nominal"], j["cover"], j["synthesis"], j["small_gain"]["reduced"]
        verdict = "passes" if sg["passes"] else "FAILS"
        lines += [
            f"## Operating point {d.label}"
            + (" (trunk motor angle, motor rad)" if is_number(d.operating_point) else ""), "",
            "| quantity | value | unit |", "|---|---|---|",
            f"| families (amplitudes) | {', '.join(_text(a) for a in d.amplitudes)} | motor rad |",
            f"| frequencies, fit band | {j['data']['n_frequencies']} in "
            f"[{j['data']['frequency_range_rad_s'][0]:g}, "
            f"{j['data']['frequency_range_rad_s'][1]:g}]; band "
            f"[{d.config.band_rad_s[0]:g}, {d.config.band_rad_s[1]:g}] | rad/s |",
            f"| nominal G_P = (c3 s^2 - c0)/D(s), D {nom['denominator_source']} | "
            f"c3 = {nom['c3']:.5g}, c0 = {nom['c0']:.5g} (eq. 9: 7.1, 144.1) | "
            "ZMP/motor rad x (rad/s)^2, x (rad/s)^4 |",
            f"| DC gain -c0/a0 | {nom['dc_gain']:.5g} | normalised ZMP per motor rad |",
            f"| right-half-plane zero sqrt(c0/c3) | {nom['rhp_zero_rad_s']:.4g} | rad/s |",
            f"| cover W_G | order {cov['order']}, bounds every point: "
            f"{'yes' if cov['bounds_all_points'] else 'NO'}, largest deviation "
            f"{cov['largest_deviation']:.3g} | - |",
            f"| gamma_opt, gamma | {_fmt(syn['gamma_optimal'])}, {syn['gamma']:.4g} | - |",
            f"| reduced costs W_G T, W_P S, W_u C S | {syn['reduced_costs']['w_g_t']:.3f}, "
            f"{syn['reduced_costs']['w_p_s']:.3f}, {syn['reduced_costs']['w_u_c_s']:.3f} | - |",
            f"| regulator order (full -> BST) | {syn['full_order']} -> "
            f"{j['controller']['order']} (bound {syn['bst_error_bound']:.3g}, "
            f"{syn['bst_marginal']}) | - |",
            f"| small gain \\|\\|W_G T\\|\\| | {sg['peak']:.3f} at "
            f"{sg['peak_frequency_rad_s']:.3g} rad/s: {verdict} | -, rad/s |",
            f"| sampled loop (ideal servo) | spectral radius "
            f"{j['discrete_loop']['spectral_radius']:.6f}, period "
            f"{d.config.sample_period_s * 1e3:g} ms, {d.config.discretization} | - |", ""]
        if d.warnings:
            lines += ["Warnings:", ""] + [f"- {w}" for w in d.warnings] + [""]
    lines += ["Files: `design.json` (all numbers), `schedule.yaml` (the sampled regulator per "
              "region), `figures/` (Figs. 13-15, 18-19 per operating point).", ""]
    return "\n".join(lines)


def _fmt(value) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _move_into_place(tmp: Path, out: Path) -> None:
    """Move the finished files from ``tmp`` into ``out`` (created if missing)."""
    if not out.exists():
        tmp.rename(out)
        return
    if not out.is_dir():
        fail("--out", "a directory (or a path that does not exist yet)", str(out))
    for item in tmp.iterdir():
        dest = out / item.name
        if dest.is_dir() and not dest.is_symlink():
            shutil.rmtree(dest)
        item.replace(dest)
    tmp.rmdir()


def write_design_outputs(designs: dict, out_dir, *, source: str | None = None,
                         figures: bool = True) -> list:
    """Write ``design.json``, ``design.md``, ``schedule.yaml`` and ``figures/`` under ``out_dir``.

    Everything is written into a temporary directory next to ``out_dir`` first and moved
    into place only when all of it succeeded. Returns the paths (relative to ``out_dir``).
    """
    if not designs:
        fail("designs", "at least one operating point's design", designs)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        fail("--out", "a directory (or a path that does not exist yet)", str(out))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        tmp.chmod(0o777 & ~_umask())  # mkdtemp makes it private; the result should not be
        doc = {"source": source, "method": "Caballero et al. 2004, secs. 7.1-7.2, 10",
               "units": {"frequency": "rad/s", "magnitude": "normalised ZMP per trunk motor rad",
                         "operating_point": "trunk motor angle [motor rad] (or a label)",
                         "controller": "zmp_error [normalised ZMP] -> trunk motor angle "
                                       "[motor rad]", "sample_period": "s"},
               "config": dataclasses.asdict(next(iter(designs.values())).config),
               "operating_points": {d.label: d.to_dict() for d in designs.values()}}
        write_json(tmp / "design.json", doc)
        (tmp / "design.md").write_text(_markdown(designs, source))
        (tmp / "schedule.yaml").write_text(
            _SCHEDULE_HEADER + yaml.safe_dump(regulator_schedule(designs), sort_keys=False,
                                              default_flow_style=None, width=100))
        if figures:
            for d in designs.values():
                _figures(d, tmp / "figures")
        written = sorted(p.relative_to(tmp) for p in tmp.rglob("*") if p.is_file())
        _move_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return written


def run_measured_design(csv_path, out_dir, config: DesignConfig | None = None, *,
                        operating_points=None, figures: bool = True, progress=None) -> dict:
    """Read a measured CSV, design every (or the selected) operating point, write the outputs.

    ``operating_points``: labels or numbers to keep (default all). Nothing is written when
    any step fails. Returns ``{point: MeasuredDesign}``.
    """
    source = str(csv_path)
    data = read_frd_csv(csv_path)
    if operating_points:
        data = _select(data, operating_points, source)
    designs = design_operating_points(data, config, source=source, progress=progress)
    write_design_outputs(designs, out_dir, source=source, figures=figures)
    return designs


def _select(data: dict, wanted, source: str) -> dict:
    labels = {operating_point_label(p): p for p in data}
    out = {}
    for w in wanted:
        key = operating_point_label(w)
        if key not in labels:
            try:
                key = operating_point_label(float(w))
            except (TypeError, ValueError):
                pass
        if key not in labels:
            fail(f"{source}: operating point", f"one with data in the file: "
                 f"{', '.join(labels)}", w)
        out[labels[key]] = data[labels[key]]
    return out
