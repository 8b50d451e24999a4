"""Whether a controller can pass, and what it costs (Caballero et al. 2004, sec. 7.2, eqs. 9-14).

Two answers. (1) Eq. 9's right-half-plane zero z = sqrt(144.1/7.1) = 4.505 rad/s pins S(z) = 1
for every stabilising controller, so ||W_P S||_inf >= |W_P(z)| (the interpolation bound):
with eq. 13's W_P no controller reaches nominal performance, hence none robust performance.
(2) Robust stability alone: the largest uniform scaling a of W_G for which the package's own
design chain (eq. 14 with a W_G, W_P and W_u as designed, BST to sixth order) returns a
controller with ||a W_G T||_inf < 1, by bisection; and, with eq. 10 kept whole, the largest
fraction rho of eq. 13's W_P for which it does, which is what robust stability costs.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass
from functools import lru_cache

import control as ct
import numpy as np

from biped_zmp.design import chain, hinf
from biped_zmp.design.weights import MixedSensitivityWeights
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import check_choice, check_number

__all__ = [
    "rhp_zero_rad_s",
    "interpolation_bound",
    "ScalingSynthesis",
    "largest_passing_scaling",
]


def rhp_zero_rad_s(plant=None) -> float:
    """The plant's right-half-plane zero [rad/s] (eq. 9: +sqrt(144.1/7.1) = 4.505)."""
    g = pm.plant_gp() if plant is None else plant
    zeros = np.atleast_1d(ct.ss(g).zeros())
    rhp = zeros[(zeros.real > 0) & (np.abs(zeros.imag) < 1e-9 * np.abs(zeros))]
    return float(np.min(rhp.real)) if rhp.size else math.nan


def interpolation_bound(w_p=None, plant=None) -> dict:
    """|W_P(z)| at the RHP zero z: a floor on ||W_P S||_inf under any stabilising controller.

    S(z) = 1 because T(z) = G(z) K(z) S(z) = 0 (internal stability forbids cancelling z), and
    W_P S is stable and analytic in the right half plane, so the maximum modulus principle
    gives ||W_P S||_inf >= |W_P(z) S(z)| = |W_P(z)|.
    """
    w = pm.performance_weight_wp_printed() if w_p is None else w_p
    z = rhp_zero_rad_s(plant)
    value = float(abs(complex(np.asarray(w(z)).ravel()[0])))
    return {"rhp_zero_rad_s": z, "w_p_at_zero": value, "nominal_performance_possible": value < 1.0}


@dataclass(frozen=True)
class ScalingSynthesis:
    """The largest W_G scaling whose design passes small gain, and its cost."""

    scaled: str  # "w_g" (a W_G, eq. 13's W_P) or "w_p" (eq. 10's W_G, rho W_P)
    scaling: float  # largest a (or rho) found with ||W_G T|| < 1 for the chain's reduced
    # controller, W_G scaled by a for "w_g"; nan when even the smallest tried fails
    w_g_t_at_scaling: float  # ||a W_G T||_inf of that controller
    w_g_t_eq10: float  # its ||W_G T||_inf against eq. 10 itself
    w_p_s: float  # ||W_P S||_inf of that controller (eq. 13)
    w_p_s_paper_design: float  # the same for the chain at a = 1
    crossover_rad_s: float  # |L| = 1 of that controller
    crossover_rad_s_paper_design: float
    bisection_steps: int
    tested: list  # [(a, ||a W_G T||)] in the order tried

    def to_dict(self) -> dict:
        return asdict(self)


# Cached: both bisections of reproduce start from the paper's design (scale 1), and the
# chain is deterministic.
@lru_cache(maxsize=4)
def _design_at(scale: float, scaled: str = "w_g"):
    w = MixedSensitivityWeights.paper()
    a, rho = (scale, 1.0) if scaled == "w_g" else (1.0, scale)
    weights = MixedSensitivityWeights(w_g=a * w.w_g, w_p=rho * w.w_p, w_u=w.w_u)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if scale == 1.0:
            # The paper's weights with the roll-off: the chain's own design (cached there,
            # and made anyway for the certified schedules); a W_G or W_P times 1.0 has the
            # same coefficients, so it is the same controller to the bit.
            return chain.design_regulator()
        return chain.design_regulator(weights=weights.with_rolloff(chain.ROLLOFF))


# Cached with the designs: the bisection's answer and the paper's design (in both
# bisections) are measured again after their step.
@lru_cache(maxsize=16)
def _unscaled_peaks(scale: float, scaled: str = "w_g"):
    """(||W_G T||, ||W_P S||, crossover) of :func:`_design_at`'s reduced controller against
    eqs. 10 and 13; None if the loop is unstable."""
    g = pm.plant_gpe()
    controller = _design_at(scale, scaled).reduced_scaled
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        w_g_t, w_p_s, stable = hinf.robust_stability_and_performance(g, controller)
        loop = -(ct.ss(g) * controller)
        _gm, _pm, _sm, _wg, w_c, _ws = ct.stability_margins(loop)
    if not stable:
        return None
    return w_g_t.value, w_p_s.value, float(w_c)


def _peaks(scale: float, scaled: str, w_g_scale: float):
    """(||a W_G T|| with a = ``w_g_scale``, ||W_G T||, ||W_P S||, crossover) of the design
    at ``scale``."""
    peaks = _unscaled_peaks(scale, scaled)
    if peaks is None:
        return math.inf, math.inf, math.inf, math.nan
    w_g_t, w_p_s, w_c = peaks
    return w_g_scale * w_g_t, w_g_t, w_p_s, w_c


def largest_passing_scaling(
    scaled: str = "w_g", lo: float = 0.05, hi: float = 1.0, steps: int = 8
) -> ScalingSynthesis:
    """Bisection on the scaling in [lo, hi] for the chain's reduced controller to pass RS.

    ``scaled="w_g"``: a W_G with eq. 13's W_P, test ||a W_G T|| < 1; ``"w_p"``: eq. 10's W_G
    with rho W_P, test ||W_G T|| < 1. Each step runs the whole chain (mixsyn at 1.01
    gamma_opt, BST to sixth order) with the package's W_u (eq. 12 with its roll-off). ``hi``
    is tried first: if it passes, it is the answer.
    """
    check_choice("scaled", scaled, ("w_g", "w_p"))
    lo = check_number("lo", lo, 0.0, lo_open=True)
    hi = check_number("hi", hi, lo, lo_open=True)
    tested = []
    p_rs, _p_eq10, p_wps, p_wc = _peaks(1.0, "w_g", 1.0)

    def rs_of(x):
        return _peaks(x, scaled, x if scaled == "w_g" else 1.0)[0]

    tested.append((1.0, p_rs))
    best = None
    if hi == 1.0 and p_rs < 1.0:
        best = (1.0, "w_g")
    else:
        rs_lo = rs_of(lo)
        tested.append((lo, rs_lo))
        if rs_lo >= 1.0:
            best = None
        else:
            best = (lo, scaled)
            a, b = lo, hi
            for _ in range(int(steps)):
                mid = math.sqrt(a * b)
                rs = rs_of(mid)
                tested.append((mid, rs))
                if rs < 1.0:
                    a, best = mid, (mid, scaled)
                else:
                    b = mid
    if best is None:
        return ScalingSynthesis(
            scaled,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            p_wps,
            math.nan,
            p_wc,
            len(tested),
            tested,
        )
    scale, design_scaled = best
    rs, eq10, wps, wc = _peaks(scale, design_scaled, scale if scaled == "w_g" else 1.0)
    return ScalingSynthesis(scaled, scale, rs, eq10, wps, p_wps, wc, p_wc, len(tested), tested)
