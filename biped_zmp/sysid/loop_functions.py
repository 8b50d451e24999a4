"""Loop transfer functions of the cascade on the linearized prototype (Caballero et al. 2004,
sec. 7, eq. 14): the sampled outer-loop controller combined in python-control with the error
sign of :data:`biped_zmp.paper.equations.ERROR_SIGN` (:func:`loop_transfer_functions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from biped_zmp.controllers.zmp_controller import discretize_regulator
from biped_zmp.paper.equations import ERROR_SIGN
from biped_zmp.util.validation import require

__all__ = [
    "LoopTransferFunctions",
    "loop_transfer_functions",
    "discrete_outer_loop_controller",
    "frequency_response",
]


# ------------------------------------------------------------------ loop functions
def frequency_response(sys, omega) -> np.ndarray:
    """Complex SISO response at ``omega`` [rad/s] (continuous or discrete, or FRD)."""
    omega = np.atleast_1d(np.asarray(omega, float))
    if isinstance(sys, ct.FrequencyResponseData):
        resp = sys.eval(omega) if hasattr(sys, "eval") else sys(omega)
        return np.asarray(resp).reshape(-1)
    resp = ct.frequency_response(sys, omega)
    return np.asarray(resp.complex).reshape(-1)


@dataclass
class LoopTransferFunctions:
    """L, S, T and the control sensitivity K S of one loop (standard negative feedback).

    With u = C e and e = ``error_sign`` (r - y): K = error_sign C, L = G K, S = 1/(1 + L),
    T = L/(1 + L), CS = K S (reference -> trunk motor set point; |K S| = |C S|).
    """

    L: ct.StateSpace
    S: ct.StateSpace
    T: ct.StateSpace
    CS: ct.StateSpace
    error_sign: int
    sample_period_s: float | None
    closed_loop_poles: np.ndarray

    @property
    def stable(self) -> bool:
        p = self.closed_loop_poles
        if self.sample_period_s:
            return bool(np.all(np.abs(p) < 1.0))
        return bool(np.all(p.real < 0.0))

    def margins(self, omega=None) -> dict:
        """Gain margin, phase margin [deg] and their crossover frequencies [rad/s].

        Computed on a dense frequency grid (``ct.margin``'s polynomial method is badly
        conditioned on the discrete loop): gain crossover = lowest frequency with |L| = 1,
        phase margin there; gain margin = 1/|L| at the phase crossover (Re L < 0,
        Im L = 0) with the largest |L| < 1.
        """
        if omega is None:
            top = 1e4 if not self.sample_period_s else 0.999 * math.pi / self.sample_period_s
            omega = np.logspace(-3, math.log10(top), 20000)
        L = frequency_response(self.L, omega)
        mag = np.abs(L)
        out = {
            "gain_margin": math.inf,
            "phase_margin_deg": math.inf,
            "phase_crossover_rad_s": math.nan,
            "gain_crossover_rad_s": math.nan,
        }
        cross = np.flatnonzero((mag[:-1] - 1) * (mag[1:] - 1) < 0)
        if cross.size:
            k = cross[0]
            f = (0 - math.log(mag[k])) / (math.log(mag[k + 1]) - math.log(mag[k]))
            wc = math.exp(math.log(omega[k]) + f * (math.log(omega[k + 1]) - math.log(omega[k])))
            lc = frequency_response(self.L, [wc])[0]
            out["gain_crossover_rad_s"] = wc
            out["phase_margin_deg"] = float(
                180.0 + math.degrees(math.atan2(lc.imag, lc.real))
                if lc.imag <= 0
                else math.degrees(math.atan2(lc.imag, lc.real)) - 180.0
            )
        im = L.imag
        pc = np.flatnonzero((im[:-1] * im[1:] < 0) & (L.real[:-1] < 0))
        best = None
        for k in pc:
            f = im[k] / (im[k] - im[k + 1])
            wp = math.exp(math.log(omega[k]) + f * (math.log(omega[k + 1]) - math.log(omega[k])))
            lp = abs(frequency_response(self.L, [wp])[0])
            if lp < 1 and (best is None or lp > best[1]):
                best = (wp, lp)
        if best is not None:
            out["phase_crossover_rad_s"] = best[0]
            out["gain_margin"] = 1.0 / best[1]
        return out


def discrete_outer_loop_controller(
    controller, sample_period_s: float = 0.9e-3, *, delay_samples: int = 1
) -> ct.StateSpace:
    """The outer loop as :class:`~biped_zmp.controllers.zmp_controller.ZmpHinfController` runs it.

    Speed regulator R(s) = s C(s) discretised by Tustin
    (:func:`~biped_zmp.controllers.zmp_controller.discretize_regulator`), the position set point the
    forward-Euler integral ``T / (z - 1)`` of the held speed, and ``delay_samples`` samples of
    pipeline delay (the inner loop reads the set point computed at the previous sample).
    Input ``zmp_error``, output ``trunk_motor_angle``; linear part only (no limits).
    """
    T = float(sample_period_s)
    reg = discretize_regulator(controller, T, "tustin").as_statespace()
    # State-space products only: transfer-function arithmetic with poles this close to
    # z = 1 loses most of its digits.
    sys = reg * ct.ss([[1.0]], [[T]], [[1.0]], [[0.0]], T)  # x+ = x + T v, y = x
    for _ in range(int(delay_samples)):
        sys = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], T) * sys
    return ct.ss(
        sys.A,
        sys.B,
        sys.C,
        sys.D,
        T,
        inputs=["zmp_error"],
        outputs=["trunk_motor_angle"],
        name="C_discrete",
    )


def loop_transfer_functions(
    plant,
    controller,
    *,
    error_sign: int = ERROR_SIGN,
    sample_period_s: float | None = None,
    plant_discretization: str = "zoh",
) -> LoopTransferFunctions:
    """L, S, T, K S of the ZMP loop from a (linearized) plant and a controller.

    Parameters
    ----------
    plant : LTI
        SISO ``trunk_motor_angle`` -> ``zmp`` (e.g. ``linearize_prototype().trunk_to_zmp`` or
        eq. 9), continuous.
    controller : LTI
        SISO u = C e, continuous or discrete (e.g. :func:`discrete_outer_loop_controller`).
        For the printed eqs. 15/16 use the unscaled form (Du/De) C
        (:func:`biped_zmp.design.hinf.unscaled_controller`).
    error_sign : {-1, +1}
        e = error_sign (zmp_ref - zmp); default the printed controllers' -1
        (:data:`biped_zmp.paper.equations.ERROR_SIGN`, e = zmp - zmp_ref).
    sample_period_s : float, optional
        If the controller is discrete, its sample period is used and the plant is
        discretised (``plant_discretization``, default zero-order hold).  If given with a
        continuous controller, the controller is discretised by Tustin.

    Returns
    -------
    LoopTransferFunctions
    """
    require(error_sign in (-1, 1), "error_sign", "-1 or +1", error_sign)
    g = ct.ss(plant)
    c = ct.ss(controller)
    if g.ninputs != 1 or g.noutputs != 1 or c.ninputs != 1 or c.noutputs != 1:
        raise ValueError("loop_transfer_functions: plant and controller must be SISO")
    if g.isdtime(strict=True):
        raise ValueError("loop_transfer_functions: the plant must be continuous-time")
    ts = None
    if c.isdtime(strict=True):
        ts = float(c.dt)
        if sample_period_s is not None and not math.isclose(ts, sample_period_s):
            raise ValueError(f"controller sample period {ts} != sample_period_s {sample_period_s}")
    elif sample_period_s is not None:
        ts = float(sample_period_s)
        c = ct.sample_system(c, ts, method="tustin")
    if ts is not None:
        g = ct.sample_system(g, ts, method=plant_discretization)
    k = error_sign * c
    L = g * k
    one = ct.ss([], [], [], [[1.0]], ts if ts is not None else 0)
    S = ct.feedback(one, L)
    T = ct.feedback(L, one)
    KS = ct.feedback(k, g)

    def named(sys, inp, out, name):
        return ct.ss(sys.A, sys.B, sys.C, sys.D, sys.dt, inputs=[inp], outputs=[out], name=name)

    L = named(L, "zmp_error_neg", "zmp", "L")
    S = named(S, "zmp_output_disturbance", "zmp", "S")
    T = named(T, "zmp_reference", "zmp", "T")
    KS = named(KS, "zmp_reference", "trunk_motor_angle", "CS")
    poles = np.linalg.eigvals(T.A) if T.nstates else np.zeros(0)
    return LoopTransferFunctions(
        L=L,
        S=S,
        T=T,
        CS=KS,
        error_sign=error_sign,
        sample_period_s=ts,
        closed_loop_poles=np.sort_complex(poles),
    )
