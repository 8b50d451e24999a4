"""The settings of the design chain on measured frequency responses: weights, orders, band,
margin and period (``DESIGN.yaml``, YAML 1.2 numbers), and their checks against the data.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import control as ct
import numpy as np

from biped_zmp.controllers.discrete_regulator import (
    DISCRETIZATIONS,
)
from biped_zmp.design import chain
from biped_zmp.design.frd import MIN_FREQUENCIES, frd_response, operating_point_label
from biped_zmp.design.measured_choices import COVER_ORDER_AUTO, MARGINALS, NOMINAL_FORMS
from biped_zmp.design.weights import (
    OuterLoopScaling,
    PerformanceWeightParameters,
)
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import (
    check_choice,
    check_int,
    check_number,
    check_positive,
    fail,
    is_number,
    require,
)
from biped_zmp.util.yaml_files import load_yaml

__all__ = [
    "DesignWeights",
    "DesignConfig",
    "load_design_config",
    "check_config_against_data",
    "NOMINAL_FORMS",
    "MARGINALS",
    "COVER_ORDER_AUTO",
    "ABOVE_DATA_FACTORS",
    "AUTO_COVER_TOLERANCE_DB",
]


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
        for name in (
            "peak_sensitivity",
            "steady_state_error",
            "bandwidth_rad_s",
            "w_u",
            "du_motor",
            "de_zmp",
        ):
            check_positive(f"DesignWeights.{name}", getattr(self, name))
        if self.w_u_rolloff_rad_s is not None:
            check_positive(
                "DesignWeights.w_u_rolloff_rad_s", self.w_u_rolloff_rad_s, unit="rad/s (or null)"
            )

    @property
    def performance(self) -> PerformanceWeightParameters:
        """The W_P parameters (eq. 13's form)."""
        return PerformanceWeightParameters(
            self.peak_sensitivity, self.steady_state_error, self.bandwidth_rad_s
        )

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
        ok = (
            isinstance(band, (tuple, list))
            and len(band) == 2
            and all(is_number(b) for b in band)
            and all(math.isfinite(b) for b in band)
            and 0 < band[0] < band[1]
        )
        require(
            ok, n + "band_rad_s", "two finite numbers [low, high] with 0 < low < high rad/s", band
        )
        object.__setattr__(self, "band_rad_s", (float(band[0]), float(band[1])))
        if self.rigid_corner_rad_s is not None:
            check_positive(n + "rigid_corner_rad_s", self.rigid_corner_rad_s, unit="rad/s")
        check_choice(n + "nominal", self.nominal, NOMINAL_FORMS)
        check_int(n + "denominator_order", self.denominator_order, 2, 12)
        if self.cover_order != COVER_ORDER_AUTO:
            check_int(
                n + "cover_order",
                self.cover_order,
                1,
                12,
                allowed="an integer in [1, 12] or 'auto'",
            )
        check_int(n + "max_cover_order", self.max_cover_order, 1, 12)
        if self.uncertainty_above_data is not None:
            check_positive(
                n + "uncertainty_above_data",
                self.uncertainty_above_data,
                unit="(relative, or null)",
            )
        check_number(n + "gamma_margin", self.gamma_margin, 1.0, 10.0)
        if self.gamma_level is not None:
            check_positive(n + "gamma_level", self.gamma_level)
        check_int(
            n + "reduced_order",
            self.reduced_order,
            2 if self.weights.w_u_rolloff_rad_s is not None else 1,
            30,
        )
        check_number(n + "keep_poles_above", self.keep_poles_above, hi=0.0, unit="rad/s")
        check_choice(n + "marginal", self.marginal, MARGINALS)
        check_number(n + "sample_period_s", self.sample_period_s, 0.0, 1.0, lo_open=True, unit="s")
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
                fail(
                    f"{source}: DesignConfig.weights", "a mapping of DesignWeights fields", weights
                )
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


def load_design_config(path) -> DesignConfig:
    """A :class:`DesignConfig` from a YAML file (keys as the fields; ``weights`` a mapping).

    Raises
    ------
    ValueError
        Not a file, not YAML, an unknown key, or a value outside its range (the message
        names the file and the field).
    """
    path = Path(path)
    raw = load_yaml(path, "design config file")
    return DesignConfig.from_mapping(raw, str(path))


# ------------------------------------------------------------------------------ checks
def _text(value) -> str:
    """A number as ``%g``, a label as it is (amplitudes and operating points)."""
    return operating_point_label(value)


def _grid(families: dict, where: str) -> np.ndarray:
    if not isinstance(families, dict) or not families:
        fail(
            f"{where}families",
            "an operating point with at least one measured family (amplitude -> FRD)",
            families,
        )
    grids = [frd_response(f)[0] for f in families.values()]
    omega = grids[0]
    for amplitude, w in zip(families, grids):
        if w.shape != omega.shape or not np.allclose(w, omega, rtol=1e-9, atol=0.0):
            fail(
                f"{where}frequencies of amplitude {amplitude}",
                f"the grid of the first family ({omega.size} frequencies)",
                f"{w.size} frequencies",
            )
    return omega


def _band_mask(omega, band) -> np.ndarray:
    return (omega >= band[0] * (1 - 1e-12)) & (omega <= band[1] * (1 + 1e-12))


def check_config_against_data(config: DesignConfig, families: dict, *, where: str = "") -> dict:
    """Check the band and the orders against the measured grid before anything is computed.

    Returns ``{"omega", "n_band"}``. ``where`` prefixes the messages (file, operating point).

    Raises
    ------
    ValueError
        A band with fewer than :data:`~biped_zmp.design.frd.MIN_FREQUENCIES` measured
        frequencies (or none: a band outside the data), a cover order of at least the
        number of frequencies, a denominator order above the points in the band.
    """
    omega = _grid(families, where)
    n_band = int(_band_mask(omega, config.band_rad_s).sum())
    if n_band < MIN_FREQUENCIES:
        held = "none: the band is outside the data" if n_band == 0 else f"it holds {n_band}"
        fail(
            f"{where}DesignConfig.band_rad_s",
            f"a band holding at least {MIN_FREQUENCIES} of the {omega.size} measured "
            f"frequencies in [{omega[0]:g}, {omega[-1]:g}] rad/s ({held})",
            list(config.band_rad_s),
        )
    if config.cover_order != COVER_ORDER_AUTO:
        check_int(
            f"{where}DesignConfig.cover_order",
            config.cover_order,
            1,
            omega.size - 1,
            allowed=f"an integer in [1, {omega.size - 1}] (the number of measured "
            "frequencies - 1) or 'auto'",
        )
    if config.nominal == "general":
        check_int(
            f"{where}DesignConfig.denominator_order",
            config.denominator_order,
            2,
            n_band,
            allowed=f"an integer in [2, {n_band}] (the measured frequencies in the band)",
        )
    return {"omega": omega, "n_band": n_band}
