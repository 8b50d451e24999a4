"""The weights and the scaling of the mixed-sensitivity problem (Caballero et al. 2004,
sec. 7.2, eqs. 10-13): validated dataclasses for W_G, W_P, W_u and Du/De.

How the printed numbers are read is in ``docs/readings.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import control as ct
import numpy as np

from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import check_positive

__all__ = [
    "PerformanceWeightParameters",
    "performance_weight",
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


def validate_weights(w_g, w_p, w_u) -> tuple[ct.TransferFunction, ct.TransferFunction, float]:
    """Check the three mixed-sensitivity weights and return them normalised.

    Parameters
    ----------
    w_g : TransferFunction or StateSpace
        Uncertainty weight on T. Must be SISO, stable, minimum phase and biproper.
    w_p : TransferFunction or StateSpace
        Performance weight on S. Must be SISO, stable, minimum phase and proper
        (biproper or strictly proper).
    w_u : float
        Control weight on C S: a finite positive scalar.

    Returns
    -------
    (TransferFunction, TransferFunction, float)

    Raises
    ------
    ValueError
        Naming the weight (W_G, W_P or W_u) and the cause.
    """
    tf_g = _as_siso_tf(w_g, "W_G")
    _check_weight(tf_g, "W_G", biproper=True)
    tf_p = _as_siso_tf(w_p, "W_P")
    _check_weight(tf_p, "W_P", biproper=False)
    if isinstance(w_u, (bool, np.bool_)) or not isinstance(w_u, Real):
        raise ValueError(f"W_u must be a positive scalar, got {type(w_u).__name__}")
    w_u = float(w_u)
    if not (math.isfinite(w_u) and w_u > 0.0):
        raise ValueError(f"W_u must be a finite positive scalar, got {w_u}")
    return tf_g, tf_p, w_u


@dataclass(frozen=True, eq=False)
class MixedSensitivityWeights:
    """The three weights of eq. 14, validated on construction (:func:`validate_weights`).

    All act on the *scaled* loop (G_Pe, scaled error, scaled motor angle).
    """

    w_g: ct.TransferFunction
    """W_G [-]: multiplicative uncertainty bound |G_true/G_P - 1| (eq. 10), weights T."""
    w_p: ct.TransferFunction
    """W_P [-]: performance weight (eq. 13), weights S."""
    w_u: float
    """W_u [(scaled motor angle)/(scaled ZMP error)]: control weight (eq. 12), weights C S."""

    def __post_init__(self):
        w_g, w_p, w_u = validate_weights(self.w_g, self.w_p, self.w_u)
        object.__setattr__(self, "w_g", w_g)
        object.__setattr__(self, "w_p", w_p)
        object.__setattr__(self, "w_u", w_u)

    @classmethod
    def from_parameters(
        cls, w_g=None, performance: PerformanceWeightParameters | None = None, w_u: float = pm.W_U
    ) -> MixedSensitivityWeights:
        """Build from W_G (default eq. 10), the W_P parameters (default eq. 13) and W_u."""
        w_g = pm.uncertainty_weight_wg() if w_g is None else w_g
        performance = PerformanceWeightParameters() if performance is None else performance
        return cls(w_g=w_g, w_p=performance.transfer_function(), w_u=w_u)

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
