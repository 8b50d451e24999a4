r"""Outer-loop H-infinity mixed-sensitivity design on the ZMP (Caballero et al. 2004, sec. 7.2,
eqs. 9-17).

Minimises eq. 14, :math:`\| [W_G T,\; W_P S,\; W_u C S] \|_\infty`, on the scaled plant
G_Pe (eq. 11) with :func:`control.mixsyn`, and evaluates the cost of any controller (ours or
the paper's eqs. 15 and 16) on a dense frequency grid *and* with :func:`control.system_norm`
on a balanced realization. The weights and the scaling are :mod:`biped_zmp.design.weights`;
how the printed controllers are read (error sign, Du/De, gain, output) and the costs are in
``docs/readings.md``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import control as ct
import numpy as np
import scipy.linalg
import scipy.optimize
import slycot
import slycot.exceptions

from biped_zmp.design.freqresp import (
    grid_response,
    laub_points,
    near_max,
    screening_bound,
    screening_response,
)
from biped_zmp.design.weights import (
    MixedSensitivityWeights,
    OuterLoopScaling,
    PerformanceWeightParameters,
    _degrees,
    performance_weight,
    validate_weights,
)
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import check_positive, fail

__all__ = [
    "ZMP_MINUS_REF",
    "REF_MINUS_ZMP",
    "ERROR_CONVENTIONS",
    "PAPER_ERROR_CONVENTION",
    "error_sign_of",
    "DEFAULT_GRID_RAD_S",
    "NormCheck",
    "ClosedLoopCost",
    "HinfDesign",
    "closed_loop_maps",
    "covering_grid",
    "hinf_norm_checked",
    "mixed_sensitivity_cost",
    "robust_stability_and_performance",
    "synthesize",
    "unscaled_controller",
    "speed_form",
    "zpk_data",
    "HighFrequencyGain",
    "high_frequency_gain",
    # re-exported from biped_zmp.design.weights
    "PerformanceWeightParameters",
    "performance_weight",
    "MixedSensitivityWeights",
    "validate_weights",
    "OuterLoopScaling",
]

#: e = zmp - zmp_ref (measured minus reference): error sign -1.
ZMP_MINUS_REF = "zmp - zmp_ref"
#: e = zmp_ref - zmp, the textbook convention (python-control's mixsyn): error sign +1.
REF_MINUS_ZMP = "zmp_ref - zmp"
#: Convention by error sign s, e = s (zmp_ref - zmp).
ERROR_CONVENTIONS = {-1: ZMP_MINUS_REF, 1: REF_MINUS_ZMP}
#: The convention of the paper's printed controllers and of this package
#: (:data:`biped_zmp.paper.equations.ERROR_SIGN`).
PAPER_ERROR_CONVENTION = ERROR_CONVENTIONS[pm.ERROR_SIGN]

#: Frequency grid [rad/s] for peak checks: 4000 log points 1e-3..1e4.
DEFAULT_GRID_RAD_S = np.logspace(-3.0, 4.0, 4000)


def error_sign_of(error_convention: str) -> int:
    """The sign s of ``error_convention``, e = s (zmp_ref - zmp)."""
    for sign, name in ERROR_CONVENTIONS.items():
        if error_convention == name:
            return sign
    fail("error_convention", f"{ZMP_MINUS_REF!r} or {REF_MINUS_ZMP!r}", error_convention)


def _signed(sys: ct.StateSpace, sign: int) -> ct.StateSpace:
    """``sign * sys`` for sign +-1 (negation, not a scalar product, so that the realization
    keeps its B and only C, D change sign)."""
    return -sys if sign < 0 else sys


# ---------------------------------------------------------------------------------------
# Closed-loop maps and norms
# ---------------------------------------------------------------------------------------
def _ss(sys) -> ct.StateSpace:
    return sys if isinstance(sys, ct.StateSpace) else ct.ss(sys)


def _standard_k(controller, error_convention: str) -> ct.StateSpace:
    """K with u = K (r - y), from C with u = C e under ``error_convention``: K = s C."""
    return _signed(_ss(controller), error_sign_of(error_convention))


def closed_loop_maps(plant, controller, error_convention: str = PAPER_ERROR_CONVENTION):
    """Sensitivity S, complementary sensitivity T and control sensitivity C S.

    With K = s C for e = s (zmp_ref - zmp) (K = -C for the paper's e = zmp - zmp_ref), these are
    S = 1/(1 + G K), T = G K/(1 + G K) and K S (the map from reference to motor command),
    i.e. eq. 14's maps. |K S| = |C S|.

    Parameters
    ----------
    plant : LTI
        SISO plant (e.g. G_Pe).
    controller : LTI
        SISO controller, u = C e.
    error_convention : str
        :data:`PAPER_ERROR_CONVENTION` (default, :data:`ZMP_MINUS_REF`) or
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
    return scipy.linalg.block_diag(*mats) if mats else np.zeros((0, 0))


def _gains(resp: np.ndarray, noutputs: int) -> np.ndarray:
    """The 2-norm over outputs of a single-input response, per frequency."""
    resp = np.asarray(resp).reshape(noutputs, -1)
    return np.sqrt(np.sum(np.abs(resp) ** 2, axis=0))


def _grid_peak(sys: ct.StateSpace, grid: np.ndarray, screen=None) -> tuple[float, float]:
    """The largest gain on ``grid``, refined; ``screen``: sys's (response, bound) on ``grid``
    as :func:`~biped_zmp.design.freqresp.screening_response` gives them, if already known."""

    def gain(w):
        resp = np.atleast_1d(sys(1j * np.atleast_1d(w)))
        # resp has shape (noutputs, ninputs, nw) for MIMO, (nw,) for SISO
        return _gains(resp, sys.noutputs)

    # The whole grid screened at once, then the points that can hold its maximum as
    # python-control evaluates the grid (slycot tb05ad, reduced at the grid's first
    # frequency): the maximum is python-control's to the bit.
    fast, bound = screening_response(sys, grid) if screen is None else screen
    fast_gains = _gains(fast, sys.noutputs)
    bound *= math.sqrt(sys.noutputs)  # on the 2-norm over the outputs
    top = near_max(fast_gains, bound)
    values = _gains(laub_points(sys, grid[0], grid[top]), sys.noutputs)
    if np.any(np.abs(values - fast_gains[top]) > bound + 1e-9 * np.max(values)):
        top = np.arange(grid.size)  # the screen is off: every point as python-control
        values = gain(grid)
    j = int(np.argmax(values))
    i, best = int(top[j]), float(values[j])
    w_best = float(grid[i])
    lo = np.log10(grid[max(i - 1, 0)])
    hi = np.log10(grid[min(i + 1, len(grid) - 1)])
    if hi > lo:
        res = scipy.optimize.minimize_scalar(
            lambda x: -gain(10.0**x)[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-9}
        )
        if -res.fun > best:
            best, w_best = float(-res.fun), float(10.0**res.x)
    return best, w_best


def covering_grid(grid: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """``grid`` extended, at its own density, to a decade beyond the system's fastest and
    slowest nonzero pole.  A near-optimal mixsyn controller can have a pole at 1e8 rad/s; a
    peak of W_u C S above the default grid's top (1e4 rad/s) would otherwise be missed."""
    grid = np.asarray(grid, dtype=float)
    mags = np.abs(poles[np.abs(poles) > 0]) if poles.size else np.array([])
    if mags.size == 0 or grid.size < 2:
        return grid
    per_decade = (grid.size - 1) / np.log10(grid[-1] / grid[0])
    parts = [grid]
    top, bottom = 10.0 * mags.max(), mags.min() / 10.0
    if top > grid[-1]:
        n = int(np.ceil(per_decade * np.log10(top / grid[-1]))) + 1
        parts.append(np.logspace(np.log10(grid[-1]), np.log10(top), n)[1:])
    if bottom < grid[0]:
        n = int(np.ceil(per_decade * np.log10(grid[0] / bottom))) + 1
        parts.insert(0, np.logspace(np.log10(bottom), np.log10(grid[0]), n)[:-1])
    return np.concatenate(parts)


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
    uncontrollable states), then the result is reported beside the grid peak, taken on
    ``grid`` widened to cover the system's poles (:func:`covering_grid`).
    """
    sys = _ss(sys)
    poles = _poles(sys)
    if poles.size and np.any(poles.real >= 0):
        return NormCheck(math.inf, math.inf, math.nan)
    return _norm_check(sys, covering_grid(grid, poles))


def _poles(sys: ct.StateSpace) -> np.ndarray:
    return np.linalg.eigvals(sys.A) if sys.nstates else np.array([])


def _norm_check(sys: ct.StateSpace, cover: np.ndarray, screen=None) -> NormCheck:
    """:func:`hinf_norm_checked` of a stable ``sys`` on its covering grid ``cover``."""
    grid_peak, w_peak = _grid_peak(sys, cover, screen)
    value = float(ct.system_norm(_balanced(sys), p="inf", tol=1e-10))
    return NormCheck(value=value, grid_peak=grid_peak, peak_frequency_rad_s=w_peak)


def _norms_and_stacked_norm(maps, grid: np.ndarray) -> tuple[list[NormCheck], NormCheck]:
    """:func:`hinf_norm_checked` of each single-input map and of their stack, the same
    numbers with less work: the stack is the maps' block diagonal with their shared input,
    so its screening response is theirs one above the other, computed with each map's own
    in one pass (the values kept are python-control's either way, :func:`_grid_peak`)."""
    maps = [_ss(m) for m in maps]
    stack = _stack_outputs(maps)
    poles = [_poles(m) for m in maps]
    stack_poles = _poles(stack)
    if any(p.size and np.any(p.real >= 0) for p in [*poles, stack_poles]):
        return [hinf_norm_checked(m, grid) for m in maps], hinf_norm_checked(stack, grid)
    stack_grid = covering_grid(grid, stack_poles)
    checks, stack_parts = [], []
    for m, p in zip(maps, poles):
        own = covering_grid(grid, p)
        both = np.union1d(own, stack_grid)
        resp = grid_response(m, both)
        own_resp = resp[:, :, np.searchsorted(both, own)]
        stack_parts.append(resp[:, :, np.searchsorted(both, stack_grid)])
        checks.append(_norm_check(m, own, (own_resp, screening_bound(own_resp))))
    stack_resp = np.concatenate(stack_parts, axis=0)
    stacked = _norm_check(stack, stack_grid, (stack_resp, screening_bound(stack_resp)))
    return checks, stacked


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


def mixed_sensitivity_cost(
    plant,
    controller,
    weights: MixedSensitivityWeights | None = None,
    *,
    error_convention: str = PAPER_ERROR_CONVENTION,
    grid: np.ndarray = DEFAULT_GRID_RAD_S,
) -> ClosedLoopCost:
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
        Sign of e: :data:`PAPER_ERROR_CONVENTION` (default) or the other one.
    grid : array
        Frequencies [rad/s] for the grid check.

    Returns
    -------
    ClosedLoopCost
        Norms are ``inf`` when the loop is unstable.
    """
    poles, stable, maps = _weighted_maps(plant, controller, weights, error_convention)
    if stable:
        checks, stacked = _norms_and_stacked_norm(maps, grid)
    else:
        checks = [NormCheck(math.inf, math.inf, math.nan)] * 3
        stacked = NormCheck(math.inf, math.inf, math.nan)
    return ClosedLoopCost(*checks, stacked=stacked, stable=stable, closed_loop_poles=poles)


def _weighted_maps(plant, controller, weights, error_convention):
    """The closed-loop poles, whether they are stable, and [W_G T, W_P S, W_u C S]."""
    weights = MixedSensitivityWeights.paper() if weights is None else weights
    poles = _closed_loop_poles(plant, controller, error_convention)
    stable = bool(np.all(poles.real < 0))
    s, t, ks = closed_loop_maps(plant, controller, error_convention)
    w_u_ks = weights.w_u * ks if weights.w_u_is_constant else weights.w_u_system() * ks
    return poles, stable, [ct.ss(weights.w_g) * t, ct.ss(weights.w_p) * s, w_u_ks]


def robust_stability_and_performance(
    plant,
    controller,
    weights: MixedSensitivityWeights | None = None,
    *,
    error_convention: str = PAPER_ERROR_CONVENTION,
    grid: np.ndarray = DEFAULT_GRID_RAD_S,
) -> tuple[NormCheck, NormCheck, bool]:
    """(||W_G T||, ||W_P S||, stable) of :func:`mixed_sensitivity_cost`, the same numbers,
    without the W_u C S and stacked norms it also computes."""
    _poles, stable, maps = _weighted_maps(plant, controller, weights, error_convention)
    if not stable:
        return (
            NormCheck(math.inf, math.inf, math.nan),
            NormCheck(math.inf, math.inf, math.nan),
            False,
        )
    return hinf_norm_checked(maps[0], grid), hinf_norm_checked(maps[1], grid), True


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
    gamma_optimal: float | None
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
            raise ValueError(
                f"plant is not stabilizable: mode at s = {lam:.6g} is not "
                f"controllable from the motor input"
            )
        if np.linalg.svd(np.vstack([m, c]), compute_uv=False)[-1] <= tol:
            raise ValueError(
                f"plant is not detectable: mode at s = {lam:.6g} is not "
                f"observable in the ZMP output"
            )


def _error_name(plant: ct.StateSpace) -> str:
    out = plant.output_labels[0]
    return "zmp_error_scaled" if out.endswith("_scaled") else "zmp_error"


def _named(sys: ct.StateSpace, inp: str, out: str, name: str) -> ct.StateSpace:
    return ct.ss(sys.A, sys.B, sys.C, sys.D, inputs=[inp], outputs=[out], name=name)


def synthesize(
    plant=None,
    weights: MixedSensitivityWeights | None = None,
    *,
    gamma_level: float | None = None,
    grid: np.ndarray = DEFAULT_GRID_RAD_S,
) -> HinfDesign:
    """Mixed-sensitivity H-infinity design of eq. 14 with :func:`control.mixsyn`.

    Solves min ||[W_G T; W_P S; W_u C S]||_inf as ``mixsyn(plant, w1=W_P, w2=W_u, w3=W_G)``
    and returns the controller in this package's convention (e = zmp - zmp_ref, so
    C = -K_mixsyn). The controller's order is the plant's plus the weights' (9 for eq. 14's
    weights, one more with a first-order W_u roll-off).

    Parameters
    ----------
    plant : LTI, optional
        SISO continuous-time plant; default G_Pe (eq. 11 with Du/De = ``DU_OVER_DE``).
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
            raise ValueError(
                f"plant is improper (numerator degree {n_deg} > denominator degree {d_deg})"
            )
    if gamma_level is not None:
        check_positive("gamma_level", gamma_level)
    g = _ss(plant)
    _pbh_check(g)

    w1 = ct.ss(weights.w_p)
    w2 = weights.w_u_system()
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
                out = slycot.sb10ad(
                    p.nstates, p.ninputs, p.noutputs, 1, 1, gamma, p.A, p.B, p.C, p.D, job=4
                )
                k = ct.ss(out[1], out[2], out[3], out[4])
                rcond = out[9]
    except slycot.exceptions.SlycotError as exc:
        if gamma_level is not None:
            raise RuntimeError(
                f"no stabilizing controller reaches gamma_level = {gamma_level:g} (below the "
                "optimum, or the problem is singular): " + " ".join(str(exc).split())
            ) from exc
        raise RuntimeError(
            "mixsyn failed to find a stabilizing controller: "
            + " ".join(str(exc).split())
            + " (a plant pole or zero on the imaginary axis, e.g. an integrator, or a weight "
            "that makes the problem singular, violates the H-infinity assumptions)"
        ) from exc
    if not np.all(np.isfinite(k.A)) or not math.isfinite(gamma):
        raise RuntimeError("mixsyn returned a non-finite controller or gamma")

    c_raw = _signed(k, pm.ERROR_SIGN)  # mixsyn's u = K (r - y) -> u = C e
    c_bal = _balanced(c_raw)
    check = np.logspace(-2, 3, 200)
    ref = np.asarray(c_raw(1j * check)).ravel()
    # The balanced realization is the better conditioned one (the raw mixsyn realization has
    # entries ~1e10); this only guards against balred dropping a significant state.
    if (
        c_bal.nstates == 0
        or np.max(np.abs(np.asarray(c_bal(1j * check)).ravel() - ref) / np.abs(ref)) > 1e-3
    ):
        c_bal = c_raw
    controller = _named(c_bal, _error_name(g), g.input_labels[0], "C_hinf")

    cost = mixed_sensitivity_cost(g, controller, weights, grid=grid)
    if not cost.stable:
        worst = cost.closed_loop_poles[np.argmax(cost.closed_loop_poles.real)]
        raise RuntimeError(
            f"mixsyn returned a controller that does not stabilize the plant "
            f"(closed-loop pole at {worst:.4g})"
        )
    for label, chk in (
        ("W_G T", cost.w_g_t),
        ("W_P S", cost.w_p_s),
        ("W_u C S", cost.w_u_c_s),
        ("stacked", cost.stacked),
    ):
        if chk.relative_discrepancy > 0.01:
            warnings.warn(
                f"||{label}||: system_norm {chk.value:.6g} and grid peak "
                f"{chk.grid_peak:.6g} differ by more than 1 %",
                RuntimeWarning,
                stacklevel=2,
            )
    return HinfDesign(
        controller=controller,
        gamma=gamma,
        gamma_optimal=gamma_opt,
        cost=cost,
        rcond=np.asarray(rcond),
        plant=g,
        weights=weights,
    )


# ---------------------------------------------------------------------------------------
# Controller forms
# ---------------------------------------------------------------------------------------
def unscaled_controller(controller, scaling: OuterLoopScaling | None = None) -> ct.StateSpace:
    """Controller for the unscaled plant G_P: C = (Du/De) C_e.

    ``zmp_error`` [normalised ZMP, measured minus reference] -> ``trunk_motor_angle``
    [motor units]. The loop gain is unchanged: G_P C = G_Pe C_e.

    Parameters
    ----------
    controller : LTI or HinfDesign
        A controller designed on G_Pe (scaled units), e.g. :func:`synthesize`'s or eq. 15/16.
    scaling : OuterLoopScaling, optional
        Du, De; default eq. 11's, :data:`~biped_zmp.paper.equations.DU_OVER_DE`.
    """
    if isinstance(controller, HinfDesign):
        controller = controller.controller
    c = _ss(controller)
    out = c.output_labels[0].removesuffix("_scaled") if c.output_labels else "trunk_motor_angle"
    if not out.startswith("trunk_motor"):
        out = "trunk_motor_angle"
    gain = pm.DU_OVER_DE if scaling is None else scaling.gain
    return _named(gain * c, "zmp_error", out, "C_unscaled")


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
    than the highest-power coefficient of ``tf`` when a pole is very fast.
    """
    s = _ss(sys)
    zeros = np.sort_complex(np.atleast_1d(s.zeros()))
    poles = np.sort_complex(np.linalg.eigvals(s.A)) if s.nstates else np.array([])
    s0 = 1j
    value = complex(np.asarray(s(s0)).ravel()[0])
    gain = value * np.prod(s0 - poles) / np.prod(s0 - zeros)
    return zeros, poles, float(gain.real)


@dataclass(frozen=True)
class HighFrequencyGain:
    """The high-frequency asymptote C(s) ~ k s^(-r) of a SISO system (s -> inf)."""

    relative_degree: int
    """r: the index of the first nonzero Markov parameter (0: D != 0)."""
    leading_coefficient: float
    """k: D for r = 0, C A^(r-1) B otherwise. For a strictly proper position controller
    (r = 1) it is the feedthrough of the speed form s C(s) (eq. 17's K_red: -4.015 for
    eq. 16 in scaled units, ``docs/readings.md``, (c))."""

    @property
    def limit(self) -> float:
        """lim |C(j w)| as w -> inf: |k| for r = 0, 0 otherwise."""
        return abs(self.leading_coefficient) if self.relative_degree == 0 else 0.0

    @property
    def sign(self) -> int:
        """Sign of k."""
        return int(np.sign(self.leading_coefficient))

    def to_dict(self) -> dict:
        return {
            "relative_degree": self.relative_degree,
            "leading_coefficient": self.leading_coefficient,
            "limit": self.limit,
            "sign": self.sign,
        }


def high_frequency_gain(sys, rel_tol: float = 1e-9) -> HighFrequencyGain:
    """Relative degree and leading coefficient of a SISO system from its Markov parameters.

    A Markov parameter C A^(i-1) B counts as zero when it is below ``rel_tol`` times
    ||C|| ||A^(i-1)|| ||B|| (what rounding alone would leave in it).
    """
    s = _ss(sys)
    if s.ninputs != 1 or s.noutputs != 1:
        raise ValueError(f"high_frequency_gain needs a SISO system, got {s.noutputs}x{s.ninputs}")
    d = float(np.asarray(s.D).ravel()[0])
    if d != 0.0 or s.nstates == 0:
        return HighFrequencyGain(0, d)
    a, b, c = s.A, s.B, s.C
    power = np.eye(s.nstates)
    for r in range(1, s.nstates + 1):
        markov = float((c @ power @ b).ravel()[0])
        scale = np.linalg.norm(c) * np.linalg.norm(power, 2) * np.linalg.norm(b)
        if abs(markov) > rel_tol * scale:
            return HighFrequencyGain(r, markov)
        power = power @ a
    return HighFrequencyGain(s.nstates + 1, 0.0)  # identically zero
