"""The weights and the scaling of the mixed-sensitivity problem (Caballero et al. 2004,
sec. 7.2, eqs. 10-13): validated dataclasses for W_G, W_P, W_u (eq. 12's constant or with a
high-frequency roll-off) and Du/De.

How the printed numbers are read is in ``docs/readings.md``; why the roll-off's corner and
ratio are what they are is in ``docs/reduction.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import control as ct
import numpy as np

from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import check_int, check_number, check_positive

__all__ = [
    "ROLLOFF_CORNER_RAD_S",
    "ROLLOFF_HIGH_FREQUENCY_RATIO",
    "PerformanceWeightParameters",
    "performance_weight",
    "ControlWeightRolloff",
    "validate_weights",
    "MixedSensitivityWeights",
    "OuterLoopScaling",
]


# ---------------------------------------------------------------------------------------
# Weights
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PerformanceWeightParameters:
    """Parameters of the performance weight W_P(s) = (s/M_t + w_b)/(s + A_t w_b) (sec. 7.2.2).

    1/|W_P| is the bound asked of |S|: A_t at DC, M_t at high frequency, and it crosses 1
    near w_b. Defaults are the paper's (eq. 13).
    """

    peak_sensitivity: float = pm.M_T
    """M_t [-]: allowed |S| at high frequency (limits overshoot); W_P(inf) = 1/M_t."""
    steady_state_error: float = pm.A_T
    """A_t [-]: allowed |S(0)| (steady-state error); W_P(0) = 1/A_t."""
    bandwidth_rad_s: float = pm.W_B_RAD_S
    """w_b [rad/s]: desired closed-loop bandwidth."""

    def __post_init__(self):
        for name in ("peak_sensitivity", "steady_state_error", "bandwidth_rad_s"):
            check_positive(f"PerformanceWeightParameters.{name}", getattr(self, name))

    def transfer_function(self) -> ct.TransferFunction:
        """The weight W_P as a transfer function (``zmp_error_scaled`` -> ``z_w_p``)."""
        return performance_weight(
            self.peak_sensitivity, self.steady_state_error, self.bandwidth_rad_s
        )


def performance_weight(
    peak_sensitivity: float, steady_state_error: float, bandwidth_rad_s: float
) -> ct.TransferFunction:
    """W_P(s) = (s/M_t + w_b)/(s + A_t w_b) (sec. 7.2.2; eq. 13 for (2, 1/200, 4)).

    Parameters
    ----------
    peak_sensitivity : float
        M_t [-].
    steady_state_error : float
        A_t [-].
    bandwidth_rad_s : float
        w_b [rad/s].

    Returns
    -------
    TransferFunction
        ``zmp_error_scaled`` -> ``z_w_p``.
    """
    m_t, a_t, w_b = float(peak_sensitivity), float(steady_state_error), float(bandwidth_rad_s)
    return ct.tf(
        [1.0 / m_t, w_b], [1.0, a_t * w_b], inputs="zmp_error_scaled", outputs="z_w_p", name="W_P"
    )


#: Corner of "our" W_u roll-off [rad/s]: a decade above eq. 16's crossover on eq. 9
#: (1.03 rad/s) and twice its phase crossover (3.16 rad/s), so the loop's band keeps eq. 12's
#: weight.
ROLLOFF_CORNER_RAD_S = 10.0

#: |W_u(inf)|/W_u(0) of "our" roll-off: puts W_u's pole at 1e4 rad/s, above the 0.9 ms loop's
#: Nyquist frequency (pi/0.9 ms = 3491 rad/s), so W_u rises over the whole sampled band, and
#: brings the controller's high-frequency gain below eq. 16's (``docs/reduction.md``).
ROLLOFF_HIGH_FREQUENCY_RATIO = 1000.0


@dataclass(frozen=True)
class ControlWeightRolloff:
    """A high-frequency rise of the control weight: W_u(s) = w_u F(s) with

    F(s) = ((s/w_c + 1)/(s/(r^(1/n) w_c) + 1))^n,

    F(0) = 1 (eq. 12's constant below the corner w_c), |F(inf)| = r, rising at 20 n dB/dec
    between w_c and the pole r^(1/n) w_c. A proper (biproper) lead, so mixsyn's problem stays
    regular; it bounds |C S| (and so |C|, where S ~ 1) by gamma/|W_u| above the corner.
    """

    corner_rad_s: float = ROLLOFF_CORNER_RAD_S
    """w_c [rad/s]: where W_u starts to rise (the zero of its rising factor)."""
    high_frequency_ratio: float = ROLLOFF_HIGH_FREQUENCY_RATIO
    """r [-]: |W_u(inf)|/W_u(0), > 1."""
    order: int = 1
    """n: 1 (first-order lead, 20 dB/dec) or 2 (two equal leads, 40 dB/dec)."""

    def __post_init__(self):
        n = "ControlWeightRolloff."
        check_positive(n + "corner_rad_s", self.corner_rad_s, unit="rad/s")
        ratio = check_number(
            n + "high_frequency_ratio",
            self.high_frequency_ratio,
            1.0,
            1e8,
            lo_open=True,
            allowed="a finite number in (1, 1e8] (None for no roll-off)",
        )
        order = check_int(n + "order", self.order, 1, 2)
        object.__setattr__(self, "corner_rad_s", float(self.corner_rad_s))
        object.__setattr__(self, "high_frequency_ratio", ratio)
        object.__setattr__(self, "order", order)

    @property
    def pole_rad_s(self) -> float:
        """r^(1/n) w_c [rad/s]: where W_u levels off at r w_u."""
        return self.corner_rad_s * self.high_frequency_ratio ** (1.0 / self.order)

    def transfer_function(self, w_u: float = pm.W_U) -> ct.TransferFunction:
        """W_u(s) = w_u F(s) (``trunk_motor_angle_scaled`` -> ``z_w_u``)."""
        w_u = check_positive("w_u", w_u)
        lead = ct.tf([1.0 / self.corner_rad_s, 1.0], [1.0 / self.pole_rad_s, 1.0])
        tf = ct.tf([w_u], [1.0])
        for _ in range(self.order):
            tf = tf * lead
        return ct.tf(
            tf.num[0][0],
            tf.den[0][0],
            inputs="trunk_motor_angle_scaled",
            outputs="z_w_u",
            name="W_u",
        )

    def to_dict(self) -> dict:
        return {
            "corner_rad_s": self.corner_rad_s,
            "high_frequency_ratio": self.high_frequency_ratio,
            "order": self.order,
            "pole_rad_s": self.pole_rad_s,
        }


def _as_siso_tf(weight, name: str) -> ct.TransferFunction:
    if isinstance(weight, (ct.TransferFunction, ct.StateSpace)):
        if weight.ninputs != 1 or weight.noutputs != 1:
            raise ValueError(f"{name} must be SISO, got {weight.noutputs}x{weight.ninputs}")
        if weight.isdtime(strict=True):
            raise ValueError(f"{name} must be continuous-time")
        tf = ct.tf(weight) if isinstance(weight, ct.StateSpace) else weight
        return tf
    raise ValueError(
        f"{name} must be a python-control TransferFunction or StateSpace, "
        f"got {type(weight).__name__}"
    )


def _degrees(tf: ct.TransferFunction) -> tuple[int, int]:
    num = np.trim_zeros(np.atleast_1d(np.asarray(tf.num[0][0], dtype=float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(tf.den[0][0], dtype=float)), "f")
    return len(num) - 1, len(den) - 1


def _check_weight(tf: ct.TransferFunction, name: str, *, biproper: bool) -> None:
    n_deg, d_deg = _degrees(tf)
    if n_deg < 0:
        raise ValueError(f"{name} is identically zero")
    if n_deg > d_deg:
        raise ValueError(
            f"{name} is improper (numerator degree {n_deg} > denominator degree "
            f"{d_deg}); mixsyn needs a proper weight"
        )
    if biproper and n_deg != d_deg:
        raise ValueError(
            f"{name} must be biproper (nonzero high-frequency gain), got "
            f"numerator degree {n_deg} < denominator degree {d_deg}"
        )
    poles = np.atleast_1d(tf.poles())
    if poles.size and np.any(poles.real >= 0.0):
        bad = poles[poles.real >= 0.0]
        raise ValueError(
            f"{name} must be stable: pole(s) {np.round(bad, 6)} not in the open left half plane"
        )
    zeros = np.atleast_1d(tf.zeros())
    if zeros.size and np.any(zeros.real >= 0.0):
        bad = zeros[zeros.real >= 0.0]
        raise ValueError(
            f"{name} must be minimum phase: zero(s) {np.round(bad, 6)} not in "
            f"the open left half plane"
        )


def _validate_w_u(w_u):
    if isinstance(w_u, (ct.TransferFunction, ct.StateSpace)):
        tf = _as_siso_tf(w_u, "W_u")
        n_deg, d_deg = _degrees(tf)
        if d_deg <= 0 and n_deg <= 0:  # a static gain: eq. 12's form
            w_u = float(np.real(tf.num[0][0][-1] / tf.den[0][0][-1])) if n_deg == 0 else 0.0
        else:
            _check_weight(tf, "W_u", biproper=True)
            dc = float(np.real(tf.dcgain()))
            if not (math.isfinite(dc) and dc > 0.0):
                raise ValueError(f"W_u must have a finite positive DC gain, got {dc}")
            return tf
    elif isinstance(w_u, (bool, np.bool_)) or not isinstance(w_u, Real):
        raise ValueError(
            f"W_u must be a positive scalar or a SISO weight, got {type(w_u).__name__}"
        )
    w_u = float(w_u)
    if not (math.isfinite(w_u) and w_u > 0.0):
        raise ValueError(f"W_u must be a finite positive scalar, got {w_u}")
    return w_u


def validate_weights(w_g, w_p, w_u) -> tuple[ct.TransferFunction, ct.TransferFunction, object]:
    """Check the three mixed-sensitivity weights and return them normalised.

    Parameters
    ----------
    w_g : TransferFunction or StateSpace
        Uncertainty weight on T. Must be SISO, stable, minimum phase and biproper.
    w_p : TransferFunction or StateSpace
        Performance weight on S. Must be SISO, stable, minimum phase and proper
        (biproper or strictly proper).
    w_u : float or TransferFunction or StateSpace
        Control weight on C S: a finite positive scalar (eq. 12), or a SISO weight that is
        stable, minimum phase, biproper and has a positive DC gain (e.g.
        :meth:`ControlWeightRolloff.transfer_function`). A static LTI becomes its scalar.

    Returns
    -------
    (TransferFunction, TransferFunction, float or TransferFunction)

    Raises
    ------
    ValueError
        Naming the weight (W_G, W_P or W_u) and the cause.
    """
    tf_g = _as_siso_tf(w_g, "W_G")
    _check_weight(tf_g, "W_G", biproper=True)
    tf_p = _as_siso_tf(w_p, "W_P")
    _check_weight(tf_p, "W_P", biproper=False)
    return tf_g, tf_p, _validate_w_u(w_u)


@dataclass(frozen=True, eq=False)
class MixedSensitivityWeights:
    """The three weights of eq. 14, validated on construction (:func:`validate_weights`).

    All act on the *scaled* loop (G_Pe, scaled error, scaled motor angle).
    """

    w_g: ct.TransferFunction
    """W_G [-]: multiplicative uncertainty bound |G_true/G_P - 1| (eq. 10), weights T."""
    w_p: ct.TransferFunction
    """W_P [-]: performance weight (eq. 13), weights S."""
    w_u: float | ct.TransferFunction
    """W_u [(scaled motor angle)/(scaled ZMP error)]: control weight (eq. 12: the constant
    0.15), weights C S; a transfer function when it has a roll-off."""

    def __post_init__(self):
        w_g, w_p, w_u = validate_weights(self.w_g, self.w_p, self.w_u)
        object.__setattr__(self, "w_g", w_g)
        object.__setattr__(self, "w_p", w_p)
        object.__setattr__(self, "w_u", w_u)

    @property
    def w_u_is_constant(self) -> bool:
        """True for eq. 12's form (a scalar W_u)."""
        return isinstance(self.w_u, float)

    @property
    def w_u_dc(self) -> float:
        """W_u(0): the scalar of eq. 12's form, or the DC gain of a dynamic W_u."""
        return self.w_u if self.w_u_is_constant else float(np.real(self.w_u.dcgain()))

    @property
    def w_u_high_frequency(self) -> float:
        """|W_u(j w)| as w -> inf."""
        if self.w_u_is_constant:
            return self.w_u
        num, den = self.w_u.num[0][0], self.w_u.den[0][0]
        return abs(float(np.trim_zeros(num, "f")[0] / np.trim_zeros(den, "f")[0]))

    def w_u_system(self) -> ct.StateSpace:
        """W_u as a state-space system (no state for eq. 12's constant)."""
        if self.w_u_is_constant:
            return ct.ss([], [], [], [[self.w_u]])
        return ct.ss(self.w_u)

    def with_rolloff(self, rolloff: ControlWeightRolloff | None) -> MixedSensitivityWeights:
        """The same W_G and W_P with W_u = w_u F(s) (``rolloff`` None: ``self``)."""
        if rolloff is None:
            return self
        if not isinstance(rolloff, ControlWeightRolloff):
            raise ValueError(
                f"rolloff must be a ControlWeightRolloff or None, got {type(rolloff).__name__}"
            )
        if not self.w_u_is_constant:
            raise ValueError("rolloff needs a constant W_u (eq. 12's form); this W_u is dynamic")
        return type(self)(w_g=self.w_g, w_p=self.w_p, w_u=rolloff.transfer_function(self.w_u))

    @classmethod
    def from_parameters(
        cls,
        w_g=None,
        performance: PerformanceWeightParameters | None = None,
        w_u: float = pm.W_U,
        rolloff: ControlWeightRolloff | None = None,
    ) -> MixedSensitivityWeights:
        """Build from W_G (default eq. 10), the W_P parameters (default eq. 13), W_u's low
        frequency value (default eq. 12) and its roll-off (default none, as eq. 12)."""
        w_g = pm.uncertainty_weight_wg() if w_g is None else w_g
        performance = PerformanceWeightParameters() if performance is None else performance
        return cls(w_g=w_g, w_p=performance.transfer_function(), w_u=w_u).with_rolloff(rolloff)

    @classmethod
    def paper(cls) -> MixedSensitivityWeights:
        """The paper's weights: eqs. 10, 12, 13."""
        return cls.from_parameters()


# ---------------------------------------------------------------------------------------
# Scaling
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OuterLoopScaling:
    """Input/output scaling of eq. 11: G_Pe = (Du/De) G_P.

    A scaled signal is the physical one divided by its scale.
    """

    du_motor: float = pm.DU_MOTOR
    """Du [motor units]: trunk motor angle that maps to 1 scaled unit."""
    de_zmp: float = pm.DE_ZMP
    """De [normalised ZMP]: ZMP error that maps to 1 scaled unit."""

    def __post_init__(self):
        for name in ("du_motor", "de_zmp"):
            check_positive(f"OuterLoopScaling.{name}", getattr(self, name))

    @property
    def gain(self) -> float:
        """Du/De (the paper's :data:`~biped_zmp.paper.equations.DU_OVER_DE` by default)."""
        return self.du_motor / self.de_zmp

    def scaled_plant(self, plant=None) -> ct.TransferFunction:
        """G_Pe = (Du/De) G_P (default G_P: eq. 9)."""
        if plant is None:
            return pm.plant_gpe(self.du_motor, self.de_zmp)
        return ct.tf(
            self.gain * ct.tf(plant),
            inputs="trunk_motor_angle_scaled",
            outputs="zmp_scaled",
            name="G_Pe",
        )
