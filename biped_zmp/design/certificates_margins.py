"""Disk margins of the ZMP loop at the plant input and output (python-control
``disk_margins``), set beside the classical gain and phase margins and checked against the
balanced-sensitivity formula alpha = 1/||(S - T)/2||_inf (Caballero et al. 2004, sec. 7.2).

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
            dm_w, _dgm_w, _dpm_w = ct.disk_margins(loop, omega, skew=0.0, returnall=True)
            dm, dgm, dpm = ct.disk_margins(loop, omega, skew=0.0)
            gm, pm_deg, *_ = ct.stability_margins(loop)
        dm_w = np.asarray(dm_w, float).reshape(-1)
        lw = np.asarray(ct.frequency_response(loop, omega).complex).reshape(-1)
        s = 1.0 / (1.0 + lw)
        t = lw / (1.0 + lw)
        alpha = 1.0 / float(np.max(np.abs(s - t) / 2.0))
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
