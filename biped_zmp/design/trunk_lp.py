"""The trunk motion's linear-program pieces on one foot (Caballero et al. 2004, sec. 4, eq. 2):
the rigid robot's linear coefficients at a trunk angle (ZMP per trunk acceleration, per push
newton; each motor's voltage per trunk angle, acceleration, speed and push newton), their
table over the trunk's travel, and the sparse rows of a trunk trajectory on a grid.  Shared
by the bound over every trunk motion and the re-planning outer loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from biped_zmp.model.single_support import FLAT, SingleSupportModel
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.single_support_reduced import single_support_eq2

__all__ = [
    "TrunkCoefficients",
    "trunk_coefficients",
    "TrunkTable",
    "trunk_table",
    "trajectory_equalities",
    "stack_families",
]


@dataclass(frozen=True)
class TrunkCoefficients:
    """The flat-foot robot at rest with the trunk motor at ``trunk_motor_rad`` (ankle and
    swing hip at their centres), to first order in the trunk's motion and the push."""

    trunk_motor_rad: float
    zmp_static: float  # eq. 2's exact static ZMP
    zmp_per_motor_rad: np.ndarray  # (3) eq. 2's alpha_1 [1 / motor rad]
    zmp_per_motor_rad_s2: np.ndarray  # (3) -alpha_3: the true ZMP per motor acceleration
    zmp_per_speed_squared: np.ndarray  # (3, 3) -alpha_2: the ZMP is gamma_dot^T this gamma_dot
    zmp_per_N: float  # the push's lever, the motors held (rigid robot)
    holding_V: np.ndarray  # (3) every motor's holding voltage
    volts_per_N: np.ndarray  # (3) its change per push newton
    volts_per_motor_rad: np.ndarray  # (3) per trunk motor rad (central difference, 1 rad)
    volts_per_motor_rad_s2: np.ndarray  # (3) per trunk motor acceleration (the inertia)
    trunk_volts_per_motor_rad_s: float  # the trunk's own back-EMF and friction


def trunk_coefficients(
    params: SingleSupportParams | None = None, trunk_motor_rad: float | None = None
) -> TrunkCoefficients:
    """:class:`TrunkCoefficients` at ``trunk_motor_rad`` (default: the centre)."""
    p = SingleSupportParams() if params is None else params
    model = SingleSupportModel(p)
    c = np.array(p.motor_centres_rad, dtype=float)
    g = float(c[1] if trunk_motor_rad is None else trunk_motor_rad)
    gamma = (c[0], g, c[2])
    x0 = model.rest_state(gamma)
    eq2 = single_support_eq2(p, gamma)
    u0 = model.holding_voltage(x0)
    u_f = model.holding_voltage(x0, (1.0, 0.0)) - u0
    z0 = model.zmp(model.evaluate(FLAT, x0, u0, (0.0, 0.0)))
    z_per_N = model.zmp(model.evaluate(FLAT, x0, u0 + u_f, (1.0, 0.0))) - z0
    step = np.zeros(8)
    step[2] = 1.0
    lo = max(g - 1.0, model.stop_lo[1])
    hi = min(g + 1.0, model.stop_hi[1])
    u_lo = model.holding_voltage(model.rest_state((c[0], lo, c[2])))
    u_hi = model.holding_voltage(model.rest_state((c[0], hi, c[2])))
    u_g = (u_hi - u_lo) / (hi - lo)
    mass = np.array(model.evaluate(FLAT, x0, u0, (0.0, 0.0))["mass_matrix"], dtype=float)
    volts_per = np.array([1.0 / k for k in model.kt_over_R])
    return TrunkCoefficients(
        trunk_motor_rad=g,
        zmp_static=float(eq2.zmp_static),
        zmp_per_motor_rad=np.asarray(eq2.alpha_1, dtype=float),
        zmp_per_motor_rad_s2=-np.asarray(eq2.alpha_3, dtype=float),
        zmp_per_speed_squared=-np.asarray(eq2.alpha_2, dtype=float),
        zmp_per_N=float(z_per_N),
        holding_V=np.asarray(u0, dtype=float),
        volts_per_N=np.asarray(u_f, dtype=float),
        volts_per_motor_rad=np.asarray(u_g, dtype=float),
        volts_per_motor_rad_s2=volts_per * mass[:, 1],
        trunk_volts_per_motor_rad_s=float(model.ke[1] + volts_per[1] * model.b[1]),
    )


@dataclass(frozen=True)
class TrunkTable:
    """:class:`TrunkCoefficients` on a grid over the trunk's travel (rows: grid points), for
    linear interpolation at any trunk angle."""

    trunk_motor_rad: np.ndarray  # (m)
    zmp_static: np.ndarray  # (m)
    zmp_per_motor_rad: np.ndarray  # (m, 3)
    zmp_per_motor_rad_s2: np.ndarray  # (m, 3)
    zmp_per_speed_squared: np.ndarray  # (m, 9): (3, 3) row-major
    zmp_per_N: np.ndarray  # (m)
    holding_V: np.ndarray  # (m, 3)
    volts_per_N: np.ndarray  # (m, 3)
    volts_per_motor_rad: np.ndarray  # (m, 3)
    volts_per_motor_rad_s2: np.ndarray  # (m, 3)
    trunk_volts_per_motor_rad_s: float
    stop_lo_motor_rad: float  # the trunk's end stops
    stop_hi_motor_rad: float
    voltage_limit_V: np.ndarray  # (3)
    centres_rad: np.ndarray  # (3) the motor centres

    def at(self, name: str, trunk_motor_rad):
        """Field ``name`` interpolated at ``trunk_motor_rad`` (scalar or array; clipped to the
        travel)."""
        g = np.clip(np.asarray(trunk_motor_rad, dtype=float), *self.trunk_motor_rad[[0, -1]])
        values = getattr(self, name)
        if values.ndim == 1:
            return np.interp(g, self.trunk_motor_rad, values)
        return np.stack(
            [np.interp(g, self.trunk_motor_rad, values[:, i]) for i in range(values.shape[1])],
            axis=-1,
        )


@lru_cache(maxsize=8)
def trunk_table(params: SingleSupportParams | None = None, points: int = 61) -> TrunkTable:
    """:func:`trunk_coefficients` at ``points`` trunk angles evenly over the end stops (cached;
    61 points: 11.4 motor rad apart, where the static ZMP's slope changes by at most 2 %)."""
    p = SingleSupportParams() if params is None else params
    model = SingleSupportModel(p)
    grid = np.linspace(model.stop_lo[1], model.stop_hi[1], int(points))
    rows = [trunk_coefficients(p, g) for g in grid]

    def col(name):
        a = np.array([getattr(r, name) for r in rows], dtype=float)
        a.flags.writeable = False
        return a

    grid.flags.writeable = False
    return TrunkTable(
        trunk_motor_rad=grid,
        zmp_static=col("zmp_static"),
        zmp_per_motor_rad=col("zmp_per_motor_rad"),
        zmp_per_motor_rad_s2=col("zmp_per_motor_rad_s2"),
        zmp_per_speed_squared=col("zmp_per_speed_squared").reshape(len(rows), 9),
        zmp_per_N=col("zmp_per_N"),
        holding_V=col("holding_V"),
        volts_per_N=col("volts_per_N"),
        volts_per_motor_rad=col("volts_per_motor_rad"),
        volts_per_motor_rad_s2=col("volts_per_motor_rad_s2"),
        trunk_volts_per_motor_rad_s=rows[0].trunk_volts_per_motor_rad_s,
        stop_lo_motor_rad=float(model.stop_lo[1]),
        stop_hi_motor_rad=float(model.stop_hi[1]),
        voltage_limit_V=np.array(model.Umax, dtype=float),
        centres_rad=np.array(p.motor_centres_rad, dtype=float),
    )


def trajectory_equalities(n: int, step_s: float, ig: int, iv: int, ia: int):
    """Rows ``(rows, cols, vals, rhs)`` of a trunk trajectory on ``n`` steps of ``step_s``
    with the acceleration held over each step: ``g_{k+1} = g_k + h v_k + h^2/2 a_k``,
    ``v_{k+1} = v_k + h a_k`` (angle, speed, acceleration columns from ``ig``, ``iv``,
    ``ia``), rows from 0."""
    h = float(step_s)
    k = np.arange(n)
    r = 2 * k
    rows = np.concatenate([r, r, r, r, r + 1, r + 1, r + 1])
    cols = np.concatenate([ig + k + 1, ig + k, iv + k, ia + k, iv + k + 1, iv + k, ia + k])
    ones = np.ones(n)
    vals = np.concatenate([ones, -ones, -h * ones, -0.5 * h * h * ones, ones, -ones, -h * ones])
    return rows, cols, vals, np.zeros(2 * n)


def stack_families(blocks, n: int, nv: int):
    """``(A_ub, b_ub)`` of inequality families, one row per step each: ``blocks`` is a list
    of ``(columns, values, bound)``, each column an (n) index array, each value a scalar or
    (n) array, the bound likewise (``sum values x[columns] <= bound``)."""
    k = np.arange(n)
    rows, cols, vals, b_ub = [], [], [], []
    for f, (columns, values, bound) in enumerate(blocks):
        row = f * n + k
        for col, val in zip(columns, values):
            rows.append(row)
            cols.append(np.broadcast_to(col, (n,)))
            vals.append(np.broadcast_to(val, (n,)))
        b_ub.append(np.broadcast_to(bound, (n,)))
    rows, cols, vals = (np.concatenate(v) for v in (rows, cols, vals))
    A = sp.csr_matrix((vals, (rows, cols)), shape=(len(blocks) * n, nv))
    return A, np.concatenate(b_ub)
