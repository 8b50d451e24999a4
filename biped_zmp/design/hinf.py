r"""Outer-loop H-infinity mixed-sensitivity design on the ZMP (paper section 7, eqs. 9-17).

The outer loop feeds the measured ZMP back to the trunk motor set point. The paper designs it
on the identified model G_P (eq. 9), scaled to G_Pe = (Du/De) G_P (eq. 11), by minimising
(eq. 14)

.. math:: \| [W_G T,\; W_P S,\; W_u C S] \|_\infty ,

with W_G the multiplicative uncertainty weight (eq. 10), W_P the performance weight
(eq. 13) and W_u = 0.15 the control weight (eq. 12). This module holds the weights as
dataclasses, validates them, runs :func:`control.mixsyn`, and evaluates the cost of any
controller (ours or the paper's eqs. 15 and 16) on a dense frequency grid *and* with
:func:`control.system_norm` on a balanced realization.

How the printed controllers are to be read
------------------------------------------
The paper prints neither the sign of the error nor the units of its controllers. Checking
every combination on the printed numbers (``tests/test_hinf.py`` repeats the decisive ones)
gives one consistent reading:

**(a) Sign: e = ZMP - ZMP_ref** (measured minus reference), u = C e. With this sign the loop
gain is L = -G_Pe C, S = 1/(1 - G_Pe C), T = -G_Pe C/(1 - G_Pe C), and eq. 14's formulas hold
with C replaced by K = -C (equivalently: the printed gain is +4.015 for e = ZMP_ref - ZMP).
On G_Pe, eq. 15 closes a stable loop with this sign (slowest closed-loop pole real part
-1.25 rad/s; cost 3.94) and an unstable one with the other sign (a closed-loop pole at
Re = +0.70 rad/s); eq. 16 likewise (-1.16 stable, cost 4.04; +0.70 unstable). The reading
is also physical: the plant's DC gain is negative (raising the trunk motor angle lowers the
normalised ZMP) and the printed controller's low-frequency gain is positive, so a ZMP above
the reference raises the trunk angle, which brings the ZMP down. With the printed 2.75e3
instead of 740/0.27 in G_Pe the costs are 3.93 (eq. 15) and 4.03 (eq. 16).

**(b) Scaling: the printed controllers act on the scaled plant G_Pe**, input
e/De [normalised ZMP / 0.27], output gamma/Du [motor units / 740]. On the unscaled G_P
they are 2740 times too weak: the loop is then barely active, |S| ~ 1 at low frequency and
||W_P S|| ~ 196-205 = W_P(0). The controller for the unscaled plant is
C_unscaled = (Du/De) C_e (:func:`unscaled_controller`).

**(c) Gain: K_c multiplies monic factors**, C = K_c prod(s - z)/prod(s - p), i.e. K_c is the
high-frequency gain of s C(s) (both printed controllers are strictly proper with relative
degree one, C ~ K_c/s). In this reading eq. 15 and eq. 16 share their high-frequency
asymptote (the same printed -4.015 for both) *and* their low-frequency one (eq. 15 is about
151.5 * 0.02/s = 3.03/s above 0.02 rad/s, eq. 16 is 3.01/s), and differ by 3 % (median; at
most 20 %) over 0.1-100 rad/s, as Fig. 18 says. The other reading, K_c as DC gain (Bode form
prod(1 - s/z)), makes the two differ by a factor of about 50 and gives eq. 15 a cost of 85.

**(d) Output: a motor angle** (position). C_red of eq. 16 carries the 1/s; feeding C_red e
as a speed (one more integration) gives an unstable loop for either sign. The speed set
point of eq. 17 is s C_red = K_red N_red/D_red (:func:`speed_form`).

Our own design with the same weights (:func:`synthesize`) reaches gamma = 2.574 with
||W_G T|| = 2.507, ||W_P S|| = 2.465, ||W_u C S|| = 2.525: the paper's controllers are
suboptimal for eq. 14 (3.94 and 4.04). The paper does not print its synthesis settings;
since its controller does not cancel the plant's poles (see below) it was probably computed
on a slightly different realization of the model, or stopped early in the gamma iteration.
Neither ours nor the paper's has ||W_G T|| < 1: the weights do not admit a controller that
passes the small-gain robust-stability test for the whole W_G set. At the
optimum the controller has a pole near -4e8 rad/s and ||W_u C S|| is a plateau reached only
above 1e3 rad/s; the central controller at 1.01 gamma_opt (``synthesize(gamma_level=...)``)
has its fastest poles at -970 +- 971j and -117 rad/s, peaks 2.486, 2.492, 0.444, cost 2.599.

Our controller is ninth order like eq. 15 and shares its pole at -0.02 (W_P's pole) and its
zeros at W_G's poles (-6.47 +- 2.67j, -2.68 +- 6.46j). Unlike eq. 15 its other four zeros
cancel the plant's poles (-12.65 +- 30.5j, -30.45 +- 12.6j), where eq. 15 has -8.35, -23.2,
-47.9 and a right-half-plane zero at +13.0; its remaining poles are -4.50 (the mirror of the
plant's zero at +4.505), -5.63 +- 1.93j, -2.34 +- 4.71j, -980 +- 1141j and -4.1e8, where
eq. 15 has -3.8 +- 1.1j, -1.6 +- 4.0j, -6.6 +- 4.6j and -101 +- 101j. Loop crossover: ours
1.71 rad/s (gain margin 2.59, phase margin 58 deg), eq. 15 1.06 rad/s (2.23, 62 deg).

The python-control convention
-----------------------------
:func:`control.mixsyn` builds P with :func:`control.augw`, whose measurement is
v = w - G u (reference minus output), and returns K with u = K v: S = (1 + G K)^-1. Its
weights are w1 on S, w2 on K S, w3 on T, so the paper's order [W_G T, W_P S, W_u C S]
maps to ``mixsyn(G_Pe, w1=W_P, w2=W_u, w3=W_G)``. :func:`synthesize` returns C = -K so that
our controller and the paper's share one convention (input ``zmp_error`` = ZMP - ZMP_ref).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from numbers import Real
from typing import Optional, Sequence

import numpy as np
import scipy.optimize
import control as ct
import slycot
import slycot.exceptions

from biped_zmp.paper import equations as pm

__all__ = [
    "ZMP_MINUS_REF", "REF_MINUS_ZMP", "DEFAULT_GRID_RAD_S",
    "PerformanceWeightParameters", "performance_weight", "MixedSensitivityWeights",
    "validate_weights", "OuterLoopScaling", "NormCheck", "ClosedLoopCost", "HinfDesign",
    "closed_loop_maps", "hinf_norm_checked", "mixed_sensitivity_cost", "synthesize",
    "unscaled_controller", "speed_form", "zpk_data",
]

#: Error convention of the paper's printed controllers and of this package: e = zmp - zmp_ref.
ZMP_MINUS_REF = "zmp - zmp_ref"
#: The textbook convention e = zmp_ref - zmp (python-control's mixsyn).
REF_MINUS_ZMP = "zmp_ref - zmp"

#: Frequency grid [rad/s] for peak checks: 4000 log points 1e-3..1e4.
DEFAULT_GRID_RAD_S = np.logspace(-3.0, 4.0, 4000)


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
            value = getattr(self, name)
            if not (isinstance(value, Real) and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"W_P parameter {name} must be a finite positive number, got {value!r}")

    def transfer_function(self) -> ct.TransferFunction:
        """The weight W_P as a transfer function (``zmp_error_scaled`` -> ``z_w_p``)."""
        return performance_weight(self.peak_sensitivity, self.steady_state_error,
                                  self.bandwidth_rad_s)


def performance_weight(peak_sensitivity: float, steady_state_error: float,
                       bandwidth_rad_s: float) -> ct.TransferFunction:
    """W_P(s) = (s/M_t + w_b)/(s + A_t w_b) (section 7.2.2; eq. 13 for (2, 1/200, 4)).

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
    return ct.tf([1.0 / m_t, w_b], [1.0, a_t * w_b], inputs="zmp_error_scaled",
                 outputs="z_w_p", name="W_P")


def _as_siso_tf(weight, name: str) -> ct.TransferFunction:
    if isinstance(weight, (ct.TransferFunction, ct.StateSpace)):
        if weight.ninputs != 1 or weight.noutputs != 1:
            raise ValueError(f"{name} must be SISO, got {weight.noutputs}x{weight.ninputs}")
        if weight.isdtime(strict=True):
            raise ValueError(f"{name} must be continuous-time")
        tf = ct.tf(weight) if isinstance(weight, ct.StateSpace) else weight
        return tf
    raise ValueError(f"{name} must be a python-control TransferFunction or StateSpace, "
                     f"got {type(weight).__name__}")


def _degrees(tf: ct.TransferFunction) -> tuple[int, int]:
    num = np.trim_zeros(np.atleast_1d(np.asarray(tf.num[0][0], dtype=float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(tf.den[0][0], dtype=float)), "f")
    return len(num) - 1, len(den) - 1


def _check_weight(tf: ct.TransferFunction, name: str, *, biproper: bool) -> None:
    n_deg, d_deg = _degrees(tf)
    if n_deg < 0:
        raise ValueError(f"{name} is identically zero")
    if n_deg > d_deg:
        raise ValueError(f"{name} is improper (numerator degree {n_deg} > denominator degree "
                         f"{d_deg}); mixsyn needs a proper weight")
    if biproper and n_deg != d_deg:
        raise ValueError(f"{name} must be biproper (nonzero high-frequency gain), got "
                         f"numerator degree {n_deg} < denominator degree {d_deg}")
    poles = np.atleast_1d(tf.poles())
    if poles.size and np.any(poles.real >= 0.0):
        bad = poles[poles.real >= 0.0]
        raise ValueError(f"{name} must be stable: pole(s) {np.round(bad, 6)} not in the open "
                         f"left half plane")
    zeros = np.atleast_1d(tf.zeros())
    if zeros.size and np.any(zeros.real >= 0.0):
        bad = zeros[zeros.real >= 0.0]
        raise ValueError(f"{name} must be minimum phase: zero(s) {np.round(bad, 6)} not in "
                         f"the open left half plane")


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
    def from_parameters(cls, w_g=None, performance: Optional[PerformanceWeightParameters] = None,
                        w_u: float = pm.W_U) -> "MixedSensitivityWeights":
        """Build from W_G (default eq. 10), the W_P parameters (default eq. 13) and W_u."""
        w_g = pm.uncertainty_weight_wg() if w_g is None else w_g
        performance = PerformanceWeightParameters() if performance is None else performance
        return cls(w_g=w_g, w_p=performance.transfer_function(), w_u=w_u)

    @classmethod
    def paper(cls) -> "MixedSensitivityWeights":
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
            value = getattr(self, name)
            if not (isinstance(value, Real) and math.isfinite(value) and value > 0):
                raise ValueError(f"scaling {name} must be a finite positive number, "
                                 f"got {value!r}")

    @property
    def gain(self) -> float:
        """Du/De = 2740.74 for the paper (printed as 2.75e3 in eq. 11)."""
        return self.du_motor / self.de_zmp

    def scaled_plant(self, plant=None) -> ct.TransferFunction:
        """G_Pe = (Du/De) G_P (default G_P: eq. 9)."""
        if plant is None:
            return pm.plant_gpe(self.du_motor, self.de_zmp)
        return ct.tf(self.gain * ct.tf(plant), inputs="trunk_motor_angle_scaled",
                     outputs="zmp_scaled", name="G_Pe")


# ---------------------------------------------------------------------------------------
# Closed-loop maps and norms
# ---------------------------------------------------------------------------------------
def _ss(sys) -> ct.StateSpace:
    return sys if isinstance(sys, ct.StateSpace) else ct.ss(sys)


def _standard_k(controller, error_convention: str) -> ct.StateSpace:
    """K with u = K (r - y), from C with u = C e under ``error_convention``."""
    c = _ss(controller)
    if error_convention == ZMP_MINUS_REF:
        return -c
    if error_convention == REF_MINUS_ZMP:
        return c
    raise ValueError(f"error_convention must be {ZMP_MINUS_REF!r} or {REF_MINUS_ZMP!r}, "
                     f"got {error_convention!r}")


def closed_loop_maps(plant, controller, error_convention: str = ZMP_MINUS_REF):
    """Sensitivity S, complementary sensitivity T and control sensitivity C S.

    With K = -C for e = zmp - zmp_ref (K = C for e = zmp_ref - zmp), these are
    S = 1/(1 + G K), T = G K/(1 + G K) and K S (the map from reference to motor command),
    i.e. eq. 14's maps. |K S| = |C S|.

    Parameters
    ----------
    plant : LTI
        SISO plant (e.g. G_Pe).
    controller : LTI
        SISO controller, u = C e.
    error_convention : str
        :data:`ZMP_MINUS_REF` (default, the paper's printed controllers) or
        :data:`REF_MINUS_ZMP`.

    Returns
    -------
    (StateSpace, StateSpace, StateSpace)
        S, T, K S, realized without cancellation (poles include the closed loop's).
    """
    g = _ss(plant)
    k = _standard_k(controller, error_convention)
    one = ct.ss([], [], [], [[1.0]])
    s = ct.feedback(one, g * k)
    t = ct.feedback(g * k, one)
    ks = ct.feedback(k, g)
    return s, t, ks


def _closed_loop_poles(plant, controller, error_convention: str) -> np.ndarray:
    g = _ss(plant)
    k = _standard_k(controller, error_convention)
    return np.sort_complex(np.linalg.eigvals(ct.feedback(g * k, ct.ss([], [], [], [[1.0]])).A))


@dataclass(frozen=True)
class NormCheck:
    """An H-infinity norm computed two ways."""

    value: float
    """``control.system_norm(p='inf')`` on a balanced minimal realization."""
    grid_peak: float
    """Largest gain on the frequency grid, refined around the largest grid point."""
    peak_frequency_rad_s: float
    """Frequency of ``grid_peak`` [rad/s]."""

    @property
    def relative_discrepancy(self) -> float:
        """|value - grid_peak| / value."""
        if not math.isfinite(self.value):
            return 0.0 if not math.isfinite(self.grid_peak) else math.inf
        return abs(self.value - self.grid_peak) / self.value


def _stack_outputs(systems: Sequence[ct.StateSpace]) -> ct.StateSpace:
    """[H1; H2; ...] for SISO systems sharing one input."""
    a = _block_diag([s.A for s in systems])
    b = np.vstack([s.B for s in systems if s.nstates] or [np.zeros((0, 1))])
    c = _block_diag([s.C for s in systems])
    d = np.vstack([s.D for s in systems])
    return ct.ss(a, b, c, d)


def _block_diag(mats):
    import scipy.linalg
    return scipy.linalg.block_diag(*mats) if mats else np.zeros((0, 0))


def _grid_peak(sys: ct.StateSpace, grid: np.ndarray) -> tuple[float, float]:
    def gain(w):
        resp = np.atleast_1d(sys(1j * np.atleast_1d(w)))
        # resp has shape (noutputs, ninputs, nw) for MIMO, (nw,) for SISO
        resp = np.asarray(resp).reshape(sys.noutputs, -1)
        return np.sqrt(np.sum(np.abs(resp) ** 2, axis=0))

    mags = gain(grid)
    i = int(np.argmax(mags))
    best, w_best = float(mags[i]), float(grid[i])
    lo = np.log10(grid[max(i - 1, 0)])
    hi = np.log10(grid[min(i + 1, len(grid) - 1)])
    if hi > lo:
        res = scipy.optimize.minimize_scalar(lambda x: -gain(10.0 ** x)[0], bounds=(lo, hi),
                                             method="bounded", options={"xatol": 1e-9})
        if -res.fun > best:
            best, w_best = float(-res.fun), float(10.0 ** res.x)
    return best, w_best


def _balanced(sys: ct.StateSpace) -> ct.StateSpace:
    """A balanced minimal realization (balred to full order), or minreal if that fails."""
    if sys.nstates == 0:
        return sys
    try:
        with warnings.catch_warnings():
            # "selected order greater than the minimal one": balred then returns the minimal
            # balanced realization, which is what we want.
            warnings.simplefilter("ignore", slycot.exceptions.SlycotResultWarning)
            return ct.balred(sys, sys.nstates)
    except Exception:  # slycot failure on a degenerate realization: fall back
        return ct.minreal(sys, verbose=False)


def hinf_norm_checked(sys, grid: np.ndarray = DEFAULT_GRID_RAD_S) -> NormCheck:
    """H-infinity norm of a stable system by ``system_norm`` after balancing and on a grid.

    :func:`control.system_norm` (slycot ``ab13dd``) can be badly wrong on an unbalanced
    realization of a mixsyn controller loop, so the system is first balanced
    (:func:`control.balred` to full order, which also removes unobservable and
    uncontrollable states), then the result is reported beside the grid peak.
    """
    sys = _ss(sys)
    poles = np.linalg.eigvals(sys.A) if sys.nstates else np.array([])
    if poles.size and np.any(poles.real >= 0):
        return NormCheck(math.inf, math.inf, math.nan)
    grid_peak, w_peak = _grid_peak(sys, np.asarray(grid, dtype=float))
    value = float(ct.system_norm(_balanced(sys), p="inf", tol=1e-10))
    return NormCheck(value=value, grid_peak=grid_peak, peak_frequency_rad_s=w_peak)


@dataclass(frozen=True, eq=False)
class ClosedLoopCost:
    """Closed-loop peaks of eq. 14 for one plant/controller pair."""

    w_g_t: NormCheck
    """||W_G T||_inf (robust stability against the W_G set needs < 1)."""
    w_p_s: NormCheck
    """||W_P S||_inf (performance)."""
    w_u_c_s: NormCheck
    """||W_u C S||_inf (control effort)."""
    stacked: NormCheck
    """||[W_G T; W_P S; W_u C S]||_inf, the cost of eq. 14."""
    stable: bool
    """All closed-loop poles in the open left half plane."""
    closed_loop_poles: np.ndarray = field(repr=False)
    """Poles of the (non-minimal) loop plant + controller [rad/s]."""

    @property
    def peaks(self) -> tuple[float, float, float]:
        """(||W_G T||, ||W_P S||, ||W_u C S||) from system_norm."""
        return self.w_g_t.value, self.w_p_s.value, self.w_u_c_s.value


def mixed_sensitivity_cost(plant, controller, weights: Optional[MixedSensitivityWeights] = None,
                           *, error_convention: str = ZMP_MINUS_REF,
                           grid: np.ndarray = DEFAULT_GRID_RAD_S) -> ClosedLoopCost:
    """Cost of eq. 14 and closed-loop stability of ``controller`` on ``plant``.

    Parameters
    ----------
    plant : LTI
        SISO plant, normally G_Pe (the weights are for the scaled loop).
    controller : LTI
        SISO controller, u = C e.
    weights : MixedSensitivityWeights, optional
        Default: the paper's (eqs. 10, 12, 13).
    error_convention : str
        Sign of e: :data:`ZMP_MINUS_REF` (default) or :data:`REF_MINUS_ZMP`.
    grid : array
        Frequencies [rad/s] for the grid check.

    Returns
    -------
    ClosedLoopCost
        Norms are ``inf`` when the loop is unstable.
    """
    weights = MixedSensitivityWeights.paper() if weights is None else weights
    poles = _closed_loop_poles(plant, controller, error_convention)
    stable = bool(np.all(poles.real < 0))
    s, t, ks = closed_loop_maps(plant, controller, error_convention)
    maps = [ct.ss(weights.w_g) * t, ct.ss(weights.w_p) * s, weights.w_u * ks]
    if stable:
        checks = [hinf_norm_checked(m, grid) for m in maps]
        stacked = hinf_norm_checked(_stack_outputs(maps), grid)
    else:
        checks = [NormCheck(math.inf, math.inf, math.nan)] * 3
        stacked = NormCheck(math.inf, math.inf, math.nan)
    return ClosedLoopCost(*checks, stacked=stacked, stable=stable, closed_loop_poles=poles)


# ---------------------------------------------------------------------------------------
# Synthesis
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class HinfDesign:
    """Result of :func:`synthesize`."""

    controller: ct.StateSpace
    """C, u = C e with e = zmp - zmp_ref, for the plant given (scaled units for G_Pe);
    balanced realization. Input ``zmp_error_scaled`` (or ``zmp_error`` for an unscaled
    plant), output named after the plant input (``trunk_motor_angle_scaled``)."""
    gamma: float
    """H-infinity bound reached by the synthesis (mixsyn's gamma, or the suboptimal level)."""
    gamma_optimal: Optional[float]
    """mixsyn's (near-)optimal gamma for these weights (None if ``gamma_level`` was given)."""
    cost: ClosedLoopCost
    """The three peaks and the stacked norm, grid and system_norm."""
    rcond: np.ndarray = field(repr=False)
    """Reciprocal condition estimates from slycot ``sb10ad``."""
    plant: ct.StateSpace = field(repr=False)
    weights: MixedSensitivityWeights = field(repr=False)

    @property
    def order(self) -> int:
        return self.controller.nstates

    @property
    def stable(self) -> bool:
        return self.cost.stable

    @property
    def closed_loop_poles(self) -> np.ndarray:
        return self.cost.closed_loop_poles

    @property
    def w_g_t(self) -> float:
        return self.cost.w_g_t.value

    @property
    def w_p_s(self) -> float:
        return self.cost.w_p_s.value

    @property
    def w_u_c_s(self) -> float:
        return self.cost.w_u_c_s.value


def _pbh_check(plant: ct.StateSpace) -> None:
    """Raise ValueError if an unstable or marginal mode is uncontrollable or unobservable."""
    a, b, c = plant.A, plant.B, plant.C
    n = a.shape[0]
    scale = max(1.0, np.linalg.norm(a, 2))
    for lam in np.linalg.eigvals(a):
        if lam.real < -1e-9 * scale:
            continue
        m = a - lam * np.eye(n)
        tol = 1e-9 * max(scale, np.linalg.norm(b), np.linalg.norm(c))
        if np.linalg.svd(np.hstack([m, b]), compute_uv=False)[-1] <= tol:
            raise ValueError(f"plant is not stabilizable: mode at s = {lam:.6g} is not "
                             f"controllable from the motor input")
        if np.linalg.svd(np.vstack([m, c]), compute_uv=False)[-1] <= tol:
            raise ValueError(f"plant is not detectable: mode at s = {lam:.6g} is not "
                             f"observable in the ZMP output")


def _error_name(plant: ct.StateSpace) -> str:
    out = plant.output_labels[0]
    return "zmp_error_scaled" if out.endswith("_scaled") else "zmp_error"


def _named(sys: ct.StateSpace, inp: str, out: str, name: str) -> ct.StateSpace:
    return ct.ss(sys.A, sys.B, sys.C, sys.D, inputs=[inp], outputs=[out], name=name)


def synthesize(plant=None, weights: Optional[MixedSensitivityWeights] = None, *,
               gamma_level: Optional[float] = None,
               grid: np.ndarray = DEFAULT_GRID_RAD_S) -> HinfDesign:
    """Mixed-sensitivity H-infinity design of eq. 14 with :func:`control.mixsyn`.

    Solves min ||[W_G T; W_P S; W_u C S]||_inf as ``mixsyn(plant, w1=W_P, w2=W_u, w3=W_G)``
    and returns the controller in this package's convention (e = zmp - zmp_ref, so
    C = -K_mixsyn).

    Parameters
    ----------
    plant : LTI, optional
        SISO continuous-time plant; default G_Pe (eq. 11 with Du/De = 740/0.27).
    weights : MixedSensitivityWeights, optional
        Default: the paper's (eqs. 10, 12, 13).
    gamma_level : float, optional
        None (default): mixsyn's gamma search, near-optimal controller. A value: skip the
        search and return the central suboptimal controller for that level (slycot
        ``sb10ad`` job 4 on the same :func:`control.augw` plant, i.e. mixsyn's problem); a
        level below the optimum raises RuntimeError. At the optimum (2.574 for the paper's
        problem) the controller has a pole near -4e8 rad/s (the X Riccati solution becomes
        singular); ``gamma_level=1.01 * gamma_opt`` already moves it to about -117 rad/s,
        which matters for a discrete implementation.
    grid : array
        Frequencies [rad/s] for the peak checks.

    Returns
    -------
    HinfDesign

    Raises
    ------
    ValueError
        Bad weights (from :class:`MixedSensitivityWeights`), a non-SISO, discrete-time or
        improper plant, or a plant with an unstable mode that is uncontrollable or
        unobservable (checked before mixsyn, whose default gamma search does not terminate
        on such plants).
    RuntimeError
        mixsyn/slycot finds no stabilizing controller (cause from slycot in the message),
        or the returned controller does not stabilize the loop.
    """
    plant = pm.plant_gpe() if plant is None else plant
    weights = MixedSensitivityWeights.paper() if weights is None else weights
    if not isinstance(weights, MixedSensitivityWeights):
        raise ValueError("weights must be a MixedSensitivityWeights")
    if not isinstance(plant, (ct.TransferFunction, ct.StateSpace)):
        raise ValueError(f"plant must be a python-control LTI system, got {type(plant).__name__}")
    if plant.ninputs != 1 or plant.noutputs != 1:
        raise ValueError(f"plant must be SISO, got {plant.noutputs}x{plant.ninputs}")
    if plant.isdtime(strict=True):
        raise ValueError("plant must be continuous-time")
    if isinstance(plant, ct.TransferFunction):
        n_deg, d_deg = _degrees(plant)
        if n_deg > d_deg:
            raise ValueError(f"plant is improper (numerator degree {n_deg} > denominator "
                             f"degree {d_deg})")
    if gamma_level is not None and not (math.isfinite(gamma_level) and gamma_level > 0):
        raise ValueError(f"gamma_level must be a finite positive number, got {gamma_level}")
    g = _ss(plant)
    _pbh_check(g)

    w1 = ct.ss(weights.w_p)
    w2 = ct.ss([], [], [], [[weights.w_u]])
    w3 = ct.ss(weights.w_g)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)  # augw's use of connect()
            if gamma_level is None:
                k, _cl, (gamma_opt, rcond) = ct.mixsyn(g, w1, w2, w3)
                gamma, gamma_opt = float(gamma_opt), float(gamma_opt)
            else:
                p = ct.augw(g, w1, w2, w3)
                gamma, gamma_opt = float(gamma_level), None
                out = slycot.sb10ad(p.nstates, p.ninputs, p.noutputs, 1, 1, gamma,
                                    p.A, p.B, p.C, p.D, job=4)
                k = ct.ss(out[1], out[2], out[3], out[4])
                rcond = out[9]
    except slycot.exceptions.SlycotError as exc:
        if gamma_level is not None:
            raise RuntimeError(
                f"no stabilizing controller reaches gamma_level = {gamma_level:g} (below the "
                "optimum, or the problem is singular): " + " ".join(str(exc).split())) from exc
        raise RuntimeError(
            "mixsyn failed to find a stabilizing controller: " + " ".join(str(exc).split())
            + " (a plant pole or zero on the imaginary axis, e.g. an integrator, or a weight "
            "that makes the problem singular, violates the H-infinity assumptions)") from exc
    if not np.all(np.isfinite(k.A)) or not math.isfinite(gamma):
        raise RuntimeError("mixsyn returned a non-finite controller or gamma")

    c_raw = -k  # e = zmp - zmp_ref
    c_bal = _balanced(c_raw)
    check = np.logspace(-2, 3, 200)
    ref = np.asarray(c_raw(1j * check)).ravel()
    # The balanced realization is the better conditioned one (the raw mixsyn realization has
    # entries ~1e10); this only guards against balred dropping a significant state.
    if c_bal.nstates == 0 or np.max(np.abs(np.asarray(c_bal(1j * check)).ravel() - ref)
                                    / np.abs(ref)) > 1e-3:
        c_bal = c_raw
    controller = _named(c_bal, _error_name(g), g.input_labels[0], "C_hinf")

    cost = mixed_sensitivity_cost(g, controller, weights, grid=grid)
    if not cost.stable:
        worst = cost.closed_loop_poles[np.argmax(cost.closed_loop_poles.real)]
        raise RuntimeError(f"mixsyn returned a controller that does not stabilize the plant "
                           f"(closed-loop pole at {worst:.4g})")
    for label, chk in (("W_G T", cost.w_g_t), ("W_P S", cost.w_p_s),
                       ("W_u C S", cost.w_u_c_s), ("stacked", cost.stacked)):
        if chk.relative_discrepancy > 0.01:
            warnings.warn(f"||{label}||: system_norm {chk.value:.6g} and grid peak "
                          f"{chk.grid_peak:.6g} differ by more than 1 %", RuntimeWarning)
    return HinfDesign(controller=controller, gamma=gamma, gamma_optimal=gamma_opt,
                      cost=cost, rcond=np.asarray(rcond), plant=g, weights=weights)


# ---------------------------------------------------------------------------------------
# Controller forms
# ---------------------------------------------------------------------------------------
def unscaled_controller(controller,
                        scaling: OuterLoopScaling = OuterLoopScaling()) -> ct.StateSpace:
    """Controller for the unscaled plant G_P: C = (Du/De) C_e.

    ``zmp_error`` [normalised ZMP, measured minus reference] -> ``trunk_motor_angle``
    [motor units]. The loop gain is unchanged: G_P C = G_Pe C_e.

    Parameters
    ----------
    controller : LTI or HinfDesign
        A controller designed on G_Pe (scaled units), e.g. :func:`synthesize`'s or eq. 15/16.
    scaling : OuterLoopScaling
        Du, De (default 740, 0.27).
    """
    if isinstance(controller, HinfDesign):
        controller = controller.controller
    c = _ss(controller)
    out = c.output_labels[0].removesuffix("_scaled") if c.output_labels else "trunk_motor_angle"
    if not out.startswith("trunk_motor"):
        out = "trunk_motor_angle"
    return _named(scaling.gain * c, "zmp_error", out, "C_unscaled")


def speed_form(controller) -> ct.StateSpace:
    """Speed set point of eq. 17: s C(s), for a strictly proper position controller C.

    For C = (A, B, Cc, 0), s C(s) = Cc B + Cc A (sI - A)^-1 B. Output renamed from
    ``*_angle*`` to ``*_speed*`` [(motor units)/s, or scaled by Du].
    """
    if isinstance(controller, HinfDesign):
        controller = controller.controller
    c = _ss(controller)
    if np.any(c.D != 0):
        raise ValueError("speed_form needs a strictly proper controller (D = 0)")
    inp = c.input_labels[0]
    out = c.output_labels[0].replace("angle", "speed")
    sys = ct.ss(c.A, c.B, c.C @ c.A, c.C @ c.B)
    return _named(sys, inp, out, "C_speed")


def zpk_data(sys) -> tuple[np.ndarray, np.ndarray, float]:
    """Zeros, poles and gain in the paper's form K prod(s - z)/prod(s - p) (monic factors).

    The gain is evaluated from the frequency response at s = 1j, which is better conditioned
    than the leading coefficient of ``tf`` when a pole is very fast.
    """
    s = _ss(sys)
    zeros = np.sort_complex(np.atleast_1d(s.zeros()))
    poles = np.sort_complex(np.linalg.eigvals(s.A)) if s.nstates else np.array([])
    s0 = 1j
    value = complex(np.asarray(s(s0)).ravel()[0])
    gain = value * np.prod(s0 - poles) / np.prod(s0 - zeros)
    return zeros, poles, float(gain.real)
