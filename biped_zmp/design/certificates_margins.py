"""Disk margins of the ZMP loop at the plant input and output (python-control
``disk_margins``' numbers), set beside the classical gain and phase margins and checked
against the balanced-sensitivity formula alpha = 1/||(S - T)/2||_inf (Caballero et al. 2004,
sec. 7.2).

For a SISO loop the disk margin is 1/|S - 1/2| at each frequency.  python-control computes
it with one AB13MD call per frequency on a response evaluated one frequency at a time;
here the whole grid is evaluated at once (:mod:`biped_zmp.design.freqresp`) and the grid
points near the worst margin again as python-control does, so the worst margins are its
numbers to the bit and the curve agrees to roundoff (``tests/test_certificates.py``).

A disk margin is a simultaneous gain-and-phase variation the loop survives: every complex
factor f with |(f - 1)/(f + 1)| < alpha/2, so it can never exceed the classical margins,
which vary gain or phase alone.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import control as ct
import numpy as np
import slycot

from biped_zmp.design.freqresp import laub_points, near_max, screening_response
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import require

__all__ = ["DISK_GRID_RAD_S", "DiskMargins", "disk_margin_analysis"]

#: Frequencies of the disk-margin search [rad/s].
DISK_GRID_RAD_S = np.logspace(-3.0, 4.0, 3000)


@dataclass(frozen=True)
class DiskMargins:
    """Balanced (skew 0) disk margins of L = error_sign G C at one loop-breaking point."""

    where: str  # "input" or "output"
    disk_margin: float  # alpha = 1/||(S - T)/2||
    disk_gain_margin: float  # (1 + alpha/2)/(1 - alpha/2) [-], a factor
    disk_gain_margin_db: float  # the same in dB (what python-control's disk_margins returns)
    disk_phase_margin_deg: float  # 2 atan(alpha/2) [deg]
    disk_margin_from_sensitivity: float  # the same alpha from S and T directly
    worst_frequency_rad_s: float
    classical_gain_margin: float
    classical_phase_margin_deg: float
    consistent: bool  # disk <= classical (gain and phase) and the two alphas agree

    def to_dict(self) -> dict:
        return asdict(self)


def _loops(plant, controller, error_sign: int):
    g, c = ct.ss(plant), ct.ss(controller)
    sign = 1.0 if error_sign > 0 else -1.0
    # SISO: C G (broken at the input) and G C (at the output) are the same function; both are
    # computed as the definitions are, which also checks the realizations.
    return {"input": sign * (c * g), "output": sign * (g * c)}


def _balanced_disk(loop, omega: np.ndarray):
    """``control.disk_margins(loop, omega, skew=0)``'s frequency-dependent margin and its
    worst margin, gain margin [dB] and phase margin [deg], for a SISO loop; and the grid
    points where the margin was evaluated as python-control does."""
    one = ct.ss([], [], [], np.eye(1))
    st = one.feedback(loop) + 0.5 * (0.0 - 1) * one  # S - 1/2, built as python-control does
    fast, bound = screening_response(st, omega)
    size = np.abs(fast.reshape(-1))
    idx = near_max(size, bound)  # the smallest margins are where |S - 1/2| is largest
    # python-control: the response as magnitude and phase, recombined, then AB13MD (a 1 x 1
    # complex block: |.| to an ulp)
    resp = laub_points(st, omega[0], omega[idx]).reshape(-1)
    st_jw = np.abs(resp) * np.exp(1j * np.angle(resp))
    dm = np.array(
        [1.0 / slycot.ab13md(np.array([[v]]), np.array([1]), np.array([2]))[0] for v in st_jw]
    )
    if np.any(np.abs(np.abs(st_jw) - size[idx]) > bound + 1e-9 * np.max(size[idx])):
        return _balanced_disk_everywhere(loop, omega)  # the screen is off
    curve = 1.0 / size
    curve[idx] = dm
    # python-control's gain and phase margins of each margin (skew 0), the worst over the
    # grid; for margins below 2 both grow with the margin (above 2 the phase margin exceeds
    # 90 deg), so the worst are among the points re-evaluated
    dgm, dpm = [], []
    for d in dm:
        with np.errstate(divide="ignore", invalid="ignore"):
            gamma_min = (1 - 0.5 * d * 1.0) / (1 + 0.5 * d * 1.0)
            gamma_max = (1 + 0.5 * d * 1.0) / (1 - 0.5 * d * 1.0)
            gain_db = 20.0 * np.log10(np.minimum(1 / gamma_min, gamma_max))
            dgm.append(math.inf if np.isnan(gain_db) else gain_db)
            if np.isinf(gamma_max):
                dpm.append(90.0)
            else:
                c = (1 + gamma_min * gamma_max) / (gamma_min + gamma_max)
                dpm.append(math.inf if abs(c) >= 1.0 else np.rad2deg(np.arccos(c)))
    worst_dgm = math.inf if all(map(math.isinf, dgm)) else float(min(dgm))
    return curve, float(np.min(dm)), worst_dgm, float(min(dpm)), idx


def _balanced_disk_everywhere(loop, omega: np.ndarray):
    """:func:`_balanced_disk` from python-control itself."""
    dm_w = np.asarray(ct.disk_margins(loop, omega, skew=0.0, returnall=True)[0], float)
    dm, dgm, dpm = ct.disk_margins(loop, omega, skew=0.0)
    return dm_w.reshape(-1), float(dm), float(dgm), float(dpm), np.arange(omega.size)


def _sensitivity_alpha(loop, omega: np.ndarray, idx: np.ndarray) -> float:
    """1/max_w |(S - T)/2| from the loop's response at the grid points ``idx`` (those that can
    hold the maximum: (S - T)/2 is S - 1/2), as python-control's response gives it."""
    lw = laub_points(loop, omega[0], omega[idx]).reshape(-1)
    s = 1.0 / (1.0 + lw)
    t = lw / (1.0 + lw)
    return 1.0 / float(np.max(np.abs(s - t) / 2.0))


def disk_margin_analysis(
    controller, plant=None, *, error_sign: int = pm.ERROR_SIGN, omega=DISK_GRID_RAD_S
) -> dict:
    """Disk margins at the plant input and output, with the classical margins.

    Parameters
    ----------
    controller : LTI
        Unscaled regulator u = C e (e = zmp - zmp_ref for ``error_sign`` -1).
    plant : LTI, optional
        Unscaled plant; default eq. 9.

    Returns
    -------
    dict
        ``{"input": DiskMargins, "output": DiskMargins}`` and ``"omega_rad_s"``,
        ``"disk_margin_over_frequency"`` (alpha(w) at the input, for the figure).
    """
    require(error_sign in (-1, 1), "error_sign", "-1 or +1", error_sign)
    plant = pm.plant_gp() if plant is None else plant
    omega = np.asarray(omega, float)
    out = {}
    curve = None
    for where, loop in _loops(plant, controller, error_sign).items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dm_w, dm, dgm, dpm, idx = _balanced_disk(loop, omega)
            gm, pm_deg, *_ = ct.stability_margins(loop)
        alpha = _sensitivity_alpha(loop, omega, idx)
        gm = float(gm) if gm is not None else math.inf
        pm_deg = float(pm_deg) if pm_deg is not None else math.inf
        dgm_db, dpm = float(dgm), float(dpm)
        dgm = 10.0 ** (dgm_db / 20.0)
        classical_gm = gm if math.isfinite(gm) else math.inf
        # python-control reports the classical gain margin as the factor to the nearest
        # -1 crossing, which may be a reduction (< 1); the disk's gain interval is
        # [1/dgm, dgm], so compare against the nearer of gm and 1/gm.
        nearest = max(classical_gm, 1.0 / classical_gm) if classical_gm > 0 else math.inf
        consistent = bool(
            dgm <= nearest * (1 + 1e-6)
            and dpm <= abs(pm_deg) + 1e-6
            and abs(alpha - float(dm)) <= 1e-3 * alpha
        )
        out[where] = DiskMargins(
            where,
            float(dm),
            dgm,
            dgm_db,
            dpm,
            alpha,
            float(omega[int(np.argmin(dm_w))]),
            classical_gm,
            pm_deg,
            consistent,
        )
        if where == "input":
            curve = dm_w
    out["omega_rad_s"] = omega
    out["disk_margin_over_frequency"] = curve
    return out
