"""Eq. 2 (Caballero et al. 2004, sec. 4) on data and with its uncertainty (Fig. 6).

- a least-squares eq. 2 from logged runs, to compare with the closed-form coefficients of
  :mod:`biped_zmp.model.reduced_order_zmp` (the acceleration is the central difference of
  the logged speed, so the fit needs no signal the hardware would not have);
- eq. 2 linearised and seen through the force sensors' filter, as a python-control system,
  and its multiplicative uncertainty set P (1 + W_G Delta), |Delta| <= 1 (Fig. 6, eq. 10).
"""

from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.signal import butter, filtfilt

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.reduced_order_zmp import TrunkEq2Coefficients, eq2_zmp
from biped_zmp.paper import equations as paper
from biped_zmp.util.validation import check_number, fail

__all__ = [
    "Eq2Fit",
    "central_difference",
    "fit_trunk_eq2",
    "eq2_prediction",
    "eq2_transfer_function",
    "eq2_uncertain_model",
    "uncertainty_ratio",
    "validity_band",
    "Eq2OnRun",
    "eq2_on_run",
    "low_pass",
]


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


def eq2_prediction(
    coefficients: TrunkEq2Coefficients, trunk_motor_rad, trunk_speed, trunk_acceleration
) -> np.ndarray:
    """ZMP = alpha_0 + alpha_1 gamma - alpha_2 gamma_dot^2 - alpha_3 gamma_ddot."""
    c = coefficients
    gamma, speed, acc = (
        np.asarray(v, float) for v in (trunk_motor_rad, trunk_speed, trunk_acceleration)
    )
    return c.alpha_0 + c.alpha_1 * gamma - c.alpha_2 * speed**2 - c.alpha_3 * acc


def fit_trunk_eq2(t, trunk_motor_rad, trunk_speed, zmp, *, skip_s: float = 0.0) -> Eq2Fit:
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
    X = np.column_stack([np.ones_like(gamma), gamma - centre, -(speed**2), -acc[keep]])
    scale = np.max(np.abs(X), axis=0)
    if np.any(scale == 0.0):
        fail(
            "trunk_motor_rad, trunk_speed",
            "a run in which the trunk motor moves",
            "a constant trunk motor angle",
        )
    theta, *_ = np.linalg.lstsq(X / scale, y, rcond=None)
    a0c, a1, a2, a3 = theta / scale
    coefficients = TrunkEq2Coefficients(
        trunk_motor_rad=centre,
        alpha_0=float(a0c - a1 * centre),
        alpha_1=float(a1),
        alpha_2=float(a2),
        alpha_3=float(a3),
        source="least squares",
    )
    residual = y - X @ (theta / scale)
    return Eq2Fit(
        coefficients=coefficients,
        rms_residual=float(np.sqrt(np.mean(residual**2))),
        max_residual=float(np.max(np.abs(residual))),
        samples=int(y.size),
    )


def eq2_transfer_function(
    coefficients: TrunkEq2Coefficients, filter_denominator=paper.G_P_DEN
) -> ct.TransferFunction:
    """Eq. 2 linearised about its operating point, through the force sensors' filter:

    ZMP(s) / gamma(s) = (alpha_1 - alpha_3 s^2) H(s),  H(s) = den(0) / den(s),

    ``trunk_motor_angle`` [motor rad] -> ``zmp`` (normalised). The default filter is eq. 9's
    denominator, the prototype's hardware filter; the alpha_2 gamma_dot^2 term is second order
    and drops out of the linearisation.
    """
    den = np.asarray(filter_denominator, float)
    num = den[-1] * np.array([-coefficients.alpha_3, 0.0, coefficients.alpha_1])
    return ct.tf(num, den, inputs="trunk_motor_angle", outputs="zmp", name="P_eq2")


def eq2_uncertain_model(nominal, weight=None) -> ct.StateSpace:
    """Fig. 6 as an interconnection: the nominal P with multiplicative uncertainty W_G.

    Inputs ``trunk_motor_angle`` and ``uncertainty_in`` (w), outputs ``zmp`` and
    ``uncertainty_out`` (z): zmp = P (u + w), z = W_G u. Closing w = Delta z with any stable
    ||Delta||_inf <= 1 gives a plant P (1 + W_G Delta) of the set eq. 10 describes.
    ``weight`` defaults to eq. 10's W_G.
    """
    weight = paper.uncertainty_weight_wg() if weight is None else weight
    P = ct.ss(nominal)
    W = ct.ss(weight)
    plant = ct.ss(
        P.A,
        np.hstack([P.B, P.B]),
        P.C,
        np.hstack([P.D, P.D]),
        inputs=["trunk_motor_angle", "uncertainty_in"],
        outputs=["zmp"],
        name="P",
    )
    weight_block = ct.ss(
        W.A, W.B, W.C, W.D, inputs=["trunk_motor_angle"], outputs=["uncertainty_out"], name="W_G"
    )
    return ct.interconnect(
        [plant, weight_block],
        inplist=["trunk_motor_angle", "uncertainty_in"],
        inputs=["trunk_motor_angle", "uncertainty_in"],
        outlist=["P.zmp", "W_G.uncertainty_out"],
        outputs=["zmp", "uncertainty_out"],
        name="P_eq2_uncertain",
    )


def uncertainty_ratio(plant, nominal, weight, omega) -> np.ndarray:
    """|G(jw)/P(jw) - 1| / |W_G(jw)| at ``omega`` [rad/s]: <= 1 wherever G is in the set."""
    omega = np.asarray(omega, float)

    def response(system):
        return np.asarray(ct.frequency_response(system, omega).complex).reshape(-1)

    return np.abs(response(plant) / response(nominal) - 1.0) / np.abs(response(weight))


def validity_band(plant, nominal, omega, *, tolerance: float = 0.2) -> tuple[float, float]:
    """The band from ``omega[0]`` up to the first frequency where |G/P - 1| exceeds
    ``tolerance``: where the reduced model P describes G. ``(nan, nan)`` if it fails at once."""
    check_number("tolerance", tolerance, 0.0, lo_open=True)
    omega = np.asarray(omega, float)
    ratio = uncertainty_ratio(plant, nominal, ct.tf([1.0], [1.0]), omega)
    bad = np.nonzero(ratio > tolerance)[0]
    if bad.size and bad[0] == 0:
        return (float("nan"), float("nan"))
    last = omega.size - 1 if not bad.size else bad[0] - 1
    return (float(omega[0]), float(omega[last]))


@dataclass(frozen=True)
class Eq2OnRun:
    """Eq. 2 against the full prototype's true ZMP along one logged run."""

    t: np.ndarray  # [s]
    eq2_zmp: np.ndarray  # eq. 2 with the run's foot loads added statically
    true_zmp: np.ndarray  # the full plant's
    rms_error: float
    max_error: float
    band_rad_s: float | None = None  # the low-pass of the in-band comparison
    rms_error_in_band: float | None = None
    max_error_in_band: float | None = None


def low_pass(t, y, corner_rad_s):
    """Zero-phase second-order Butterworth at ``corner_rad_s`` on a uniform grid."""
    dt = float(np.median(np.diff(t)))
    b, a = butter(2, corner_rad_s / (np.pi / dt))
    return filtfilt(b, a, y, padlen=min(3 * max(len(a), len(b)), y.size - 1))


def eq2_on_run(
    params: PrototypeParams,
    t,
    plant_state,
    true_zmp,
    foot_loads=None,
    *,
    band_rad_s: float | None = None,
) -> Eq2OnRun:
    """Eq. 2 evaluated along a logged run and compared with the true ZMP.

    ``plant_state`` is the plant's logged state (8 rows in ``PlantState`` order: motor angles,
    joint angles, motor speeds, joint rates); the motor accelerations are central differences
    of the logged speeds. Masses on the foot (``foot_loads``: mass, position, mass, position)
    are outside eq. 2 and are added as the static loads they are; the platform's motion is
    not, so a run on a moving platform shows what eq. 2 leaves out.

    The raw error includes what a log cannot resolve and eq. 2 does not describe: the
    sliding-mode loop's chatter (hundreds of Hz) in the motor acceleration, which the
    compliant joints filter out of the true ZMP. With ``band_rad_s`` (e.g. the upper edge of
    :func:`validity_band`) both signals also pass the same zero-phase low-pass, and the error
    is reported in the band where eq. 2 is meant to hold.
    """
    t = np.asarray(t, float)
    x = np.asarray(plant_state, float)
    if x.ndim != 2 or x.shape[0] != 8 or x.shape[1] != t.size:
        fail("plant_state", f"an (8, {t.size}) array of the plant's logged state", x.shape)
    accelerations = np.vstack([central_difference(t, x[4]), central_difference(t, x[5])])
    # eq2_zmp takes arrays (numpy backend): the whole run in one call.
    zmp = np.asarray(eq2_zmp(params, x[0:2], x[4:6], accelerations), float)
    if foot_loads is not None:
        loads = np.asarray(foot_loads, float)
        foot = params.foot
        half = 0.5 * foot.length_m
        weight = (
            foot.mass_kg + params.leg.mass_kg + params.trunk.mass_kg
        ) * params.gravity_m_per_s2
        cop = foot.centre_position_m + half * zmp
        load_weight = params.gravity_m_per_s2 * (loads[0] + loads[2])
        load_moment = params.gravity_m_per_s2 * (loads[0] * loads[1] + loads[2] * loads[3])
        cop = (cop * weight + load_moment) / (weight + load_weight)
        zmp = (cop - foot.centre_position_m) / half
    truth = np.asarray(true_zmp, float).reshape(-1)
    error = zmp - truth
    in_band = {}
    if band_rad_s is not None:
        check_number(
            "band_rad_s",
            band_rad_s,
            0.0,
            np.pi / float(np.median(np.diff(t))),
            lo_open=True,
            hi_open=True,
            unit="rad/s (below the log's Nyquist rate)",
        )
        filtered = low_pass(t, zmp, band_rad_s) - low_pass(t, truth, band_rad_s)
        in_band = {
            "band_rad_s": float(band_rad_s),
            "rms_error_in_band": float(np.sqrt(np.mean(filtered**2))),
            "max_error_in_band": float(np.max(np.abs(filtered))),
        }
    return Eq2OnRun(
        t=t,
        eq2_zmp=zmp,
        true_zmp=truth,
        rms_error=float(np.sqrt(np.mean(error**2))),
        max_error=float(np.max(np.abs(error))),
        **in_band,
    )
