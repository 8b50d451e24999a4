"""Eq. 2 (Caballero et al. 2004, sec. 4) fitted by least squares to logged runs, and compared
with the closed-form coefficients of :mod:`biped_zmp.model.reduced_order_zmp`.

The regressors are the trunk motor angle, its squared speed and its acceleration; the
acceleration is the central difference of the logged speed, so the fit needs no signal the
hardware would not have.
"""

from dataclasses import dataclass

import numpy as np

from biped_zmp.model.reduced_order_zmp import TrunkEq2Coefficients
from biped_zmp.util.validation import check_number, fail

__all__ = ["Eq2Fit", "central_difference", "fit_trunk_eq2", "eq2_prediction"]


@dataclass(frozen=True)
class Eq2Fit:
    """A least-squares eq. 2 and how well it explains the run it was fitted to."""

    coefficients: TrunkEq2Coefficients
    rms_residual: float  # normalised ZMP
    max_residual: float
    samples: int


def central_difference(t, y) -> np.ndarray:
    """dy/dt by central differences on a (possibly uneven) time grid, one-sided at the ends."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if t.ndim != 1 or t.shape != y.shape or t.size < 3:
        fail("t, y", "1-D arrays of the same length >= 3", (t.shape, y.shape))
    if np.any(np.diff(t) <= 0):
        fail("t", "strictly increasing sample times", "a non-increasing sequence")
    return np.gradient(y, t)


def eq2_prediction(coefficients: TrunkEq2Coefficients, trunk_motor_rad, trunk_speed,
                   trunk_acceleration) -> np.ndarray:
    """ZMP = alpha_0 + alpha_1 gamma - alpha_2 gamma_dot^2 - alpha_3 gamma_ddot."""
    c = coefficients
    gamma, speed, acc = (np.asarray(v, float) for v in
                         (trunk_motor_rad, trunk_speed, trunk_acceleration))
    return c.alpha_0 + c.alpha_1 * gamma - c.alpha_2 * speed ** 2 - c.alpha_3 * acc


def fit_trunk_eq2(t, trunk_motor_rad, trunk_speed, zmp, *, skip_s: float = 0.0
                  ) -> Eq2Fit:
    """Least-squares alpha_0..alpha_3 of eq. 2 from a logged run.

    Parameters
    ----------
    t : array [s]
    trunk_motor_rad, trunk_speed : arrays [motor rad], [motor rad/s]
    zmp : array, normalised ZMP (the plant's true ZMP, or a measured one)
    skip_s : float
        Leave out the first seconds (a start-up transient).
    """
    check_number("skip_s", skip_s, 0.0)
    t = np.asarray(t, float)
    acc = central_difference(t, trunk_speed)
    keep = t >= t[0] + skip_s
    gamma = np.asarray(trunk_motor_rad, float)[keep]
    speed = np.asarray(trunk_speed, float)[keep]
    y = np.asarray(zmp, float).reshape(-1)[keep]
    if y.size < 8:
        fail("t", "a run with at least 8 samples after skip_s", y.size)
    centre = float(np.mean(gamma))
    # Regress on the deviation from the run's mean angle: better conditioned than absolute
    # motor angles of a few hundred motor rad.
    X = np.column_stack([np.ones_like(gamma), gamma - centre, -speed ** 2, -acc[keep]])
    scale = np.max(np.abs(X), axis=0)
    if np.any(scale == 0.0):
        fail("trunk_motor_rad, trunk_speed", "a run in which the trunk motor moves",
             "a constant trunk motor angle")
    theta, *_ = np.linalg.lstsq(X / scale, y, rcond=None)
    a0c, a1, a2, a3 = theta / scale
    coefficients = TrunkEq2Coefficients(trunk_motor_rad=centre, alpha_0=float(a0c - a1 * centre),
                                        alpha_1=float(a1), alpha_2=float(a2), alpha_3=float(a3),
                                        source="least squares")
    residual = y - X @ (theta / scale)
    return Eq2Fit(coefficients=coefficients, rms_residual=float(np.sqrt(np.mean(residual ** 2))),
                  max_residual=float(np.max(np.abs(residual))), samples=int(y.size))
