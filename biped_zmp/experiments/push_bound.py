"""The largest trunk push that any trunk motion could take on one foot (Caballero et al.
2004, sec. 4, eq. 2): a linear program over the whole trunk trajectory, known in advance.  It
bounds every outer loop, causal or not, on eq. 2's model at the upright posture, not on the
nonlinear robot (near the end stops it overstates the trunk's authority).  Numbers: ``docs/single_support.md``.

The robot is flat on its foot with the ankle and the swing hip held at their centres; the
trunk motor's trajectory is free within its end stops and its amplifier's 12 V (every motor's
voltage, from the rigid robot's linearised motor equations, must stay within it).  The ZMP is
eq. 2's: the exact static ZMP of the trunk's angle, bounded by its convex envelopes (toward the
toes from below, toward the heel from above: a relaxation, so the bound stays a bound), plus
the acceleration term at the upright posture, plus the push's lever.  Maximise the impulse of
the half-sine push such that the ZMP stays inside the foot over the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from biped_zmp.design.single_support import servo_model
from biped_zmp.design.trunk_lp import stack_families, trajectory_equalities, trunk_coefficients
from biped_zmp.model.single_support import SingleSupportModel
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.single_support_reduced import single_support_eq2
from biped_zmp.util.validation import check_number, fail

__all__ = ["PushBound", "static_zmp_envelopes", "largest_push_any_trunk_motion"]


@dataclass(frozen=True)
class PushBound:
    """The LP's answer for one push duration, with the trajectory that reaches it."""

    push_duration_s: float
    anticipating: bool  # may the trunk move before the push starts
    largest_push_N_s: float  # the bound
    step_s: float
    t_s: np.ndarray  # the grid
    trunk_motor_rad: np.ndarray  # the optimal trunk motor angle on it
    trunk_speed_motor_rad_s: np.ndarray
    trunk_acceleration_motor_rad_s2: np.ndarray  # held over each step (last entry 0)
    zmp_upper: np.ndarray  # the ZMP's upper envelope (the toe side) along it
    trunk_voltage_V: np.ndarray

    def trunk_program(self) -> tuple[float, np.ndarray]:
        """``(step_s, (3, m) table)``: the trajectory as motor angle, speed and the
        acceleration held over each step (``FastSingleSupport.simulate``'s trunk program)."""
        table = (
            self.trunk_motor_rad,
            self.trunk_speed_motor_rad_s,
            self.trunk_acceleration_motor_rad_s2,
        )
        return self.step_s, np.vstack(table)


@lru_cache(maxsize=8)
def static_zmp_envelopes(
    params: SingleSupportParams | None = None, samples: int = 241, refine: int = 4
):
    """Lines ``(slope, intercept)`` in the trunk motor angle [motor rad] below and above eq. 2's
    exact static ZMP over the trunk's travel between its end stops: the lower convex and upper
    concave hulls of ``samples`` points, each moved down (up) by its largest excess over the
    exact ZMP on a grid ``refine`` times finer (a hull's chord lies above a convex stretch
    between its points), so that ``max(lower) <= zmp_static <= min(upper)``.  Also returns
    the samples ``(gamma, zmp)``."""
    p = SingleSupportParams() if params is None else params
    model = SingleSupportModel(p)
    c = p.motor_centres_rad

    def zmp(gs):
        return np.array([single_support_eq2(p, (c[0], v, c[2])).zmp_static for v in gs])

    g = np.linspace(model.stop_lo[1], model.stop_hi[1], int(samples))
    z = zmp(g)

    def hull(sign):
        # Monotone chain on (g, sign z): the lower hull of sign * z.
        pts = []
        for x, y in zip(g, sign * z):
            while len(pts) >= 2:
                (x1, y1), (x2, y2) = pts[-2], pts[-1]
                if (x2 - x1) * (y - y1) - (y2 - y1) * (x - x1) <= 0.0:
                    pts.pop()
                else:
                    break
            pts.append((x, y))
        lines = []
        for (x1, y1), (x2, y2) in zip(pts, pts[1:]):
            slope = (y2 - y1) / (x2 - x1)
            lines.append((sign * slope, sign * (y1 - slope * x1)))
        return np.array(lines)

    fine = np.linspace(g[0], g[-1], (int(samples) - 1) * int(refine) + 1)
    zf = zmp(fine)
    lower, upper = hull(1.0), hull(-1.0)
    excess = np.max(np.max(lower[:, 0] * fine[:, None] + lower[:, 1], axis=1) - zf)
    lower[:, 1] -= max(excess, 0.0)
    excess = np.max(zf - np.min(upper[:, 0] * fine[:, None] + upper[:, 1], axis=1))
    upper[:, 1] += max(excess, 0.0)
    for a in (lower, upper, g, z):
        a.flags.writeable = False  # cached: shared by every caller
    return lower, upper, (g, z)


def _thin(lines: np.ndarray, keep: int) -> np.ndarray:
    # A subset of a hull's lines bounds the same side (a max of fewer lines below a convex
    # function is still below it); the first and last are kept, the ends of the travel.
    if keep < 2:
        fail("envelope_lines", "2 or more", keep)
    if len(lines) <= keep:
        return lines
    return lines[np.unique(np.linspace(0, len(lines) - 1, keep).round().astype(int))]


def largest_push_any_trunk_motion(
    push_duration_s: float,
    *,
    params: SingleSupportParams | None = None,
    start_time_s: float = 0.3,
    settle_s: float = 2.0,
    step_s: float = 0.005,
    anticipating: bool = False,
    envelope_lines: int = 12,
    zmp_limit: float = 1.0,
) -> PushBound:
    """The LP bound for a half-sine forward push of ``push_duration_s`` starting at
    ``start_time_s``, over a run of ``start + duration + settle_s`` on a grid of ``step_s``
    (the trunk's acceleration held over each step).

    Without ``anticipating`` the trunk is at rest at its centre until the push starts: what
    any controller that reacts to the push can do (a causal loop on a robot at rest sees
    nothing before it).  With it the trunk may move before the push too (it knows the push).
    ``envelope_lines`` of each envelope's hull lines are kept (evenly; fewer lines give a
    weaker envelope, still a bound).  ``zmp_limit`` (1: the foot's edges) and the params'
    voltage limits give trajectories with a margin (to run on the robot)."""
    check_number("push_duration_s", push_duration_s, 1e-3, 10.0, unit="s")
    check_number("step_s", step_s, 1e-4, 0.05, unit="s")
    check_number("zmp_limit", zmp_limit, 0.0, 1.0, lo_open=True)
    p = SingleSupportParams() if params is None else params
    model = SingleSupportModel(p)
    c = np.array(p.motor_centres_rad, dtype=float)
    k_acc = float(servo_model(p).zmp_per_motor_rad_s2[1])
    # The push's lever with the motors held (the robot rigid), and the motor equations'
    # coefficients, at the upright posture.
    co = trunk_coefficients(p)
    z_per_N, u0, u_f, u_g = co.zmp_per_N, co.holding_V, co.volts_per_N, co.volts_per_motor_rad
    u_acc, u_speed = co.volts_per_motor_rad_s2, co.trunk_volts_per_motor_rad_s
    lower, upper, _ = static_zmp_envelopes(p)
    lower, upper = (_thin(e, int(envelope_lines)) for e in (lower, upper))

    run_s = start_time_s + push_duration_s + settle_s
    n = int(math.ceil(run_s / step_s))
    t = np.arange(n + 1) * step_s
    tau = (t - start_time_s) / push_duration_s
    shape = np.where((tau >= 0.0) & (tau <= 1.0), np.sin(np.pi * np.clip(tau, 0.0, 1.0)), 0.0)
    force = 0.5 * np.pi / push_duration_s * shape  # N per N s of impulse

    # Variables: gamma_0..n (trunk motor angle), v_0..n, a_0..n-1, s (the impulse).
    ig, iv, ia, i_s = 0, n + 1, 2 * (n + 1), 3 * n + 2
    nv = 3 * n + 3
    h = step_s
    rows, cols, vals, b_eq = [0, 1], [ig, iv], [1.0, 1.0], [c[1], 0.0]
    dyn = trajectory_equalities(n, h, ig, iv, ia)
    rows = list(rows) + list(dyn[0] + 2)
    cols, vals, b_eq = list(cols) + list(dyn[1]), list(vals) + list(dyn[2]), b_eq + list(dyn[3])
    r = 2 + 2 * n
    if not anticipating:
        for k in np.nonzero(t <= start_time_s)[0][1:]:
            for col, value in ((ig + k, c[1]), (iv + k, 0.0)):
                rows.append(r)
                cols.append(col)
                vals.append(1.0)
                b_eq.append(value)
                r += 1
    A_eq = sp.csr_matrix((vals, (rows, cols)), shape=(r, nv))

    k = np.arange(n)
    fk = force[:n]
    blocks = []  # (columns, values, bound) per inequality family, one row per step

    def family(entries, bound):
        blocks.append(([c for c, _ in entries], [v for _, v in entries], bound))

    for slope, icpt in lower:
        # Toe side: max(lower lines) + k_acc a + z_F F s <= 1 (each lower line).
        family([(ig + k, slope), (ia + k, k_acc), (i_s + 0 * k, z_per_N * fk)], zmp_limit - icpt)
    for slope, icpt in upper:
        # Heel side: min(upper lines) + ... >= -1.
        family([(ig + k, -slope), (ia + k, -k_acc), (i_s + 0 * k, -z_per_N * fk)], zmp_limit + icpt)
    for i in range(3):
        # U_i = u0 + u_g (g - c) + u_f F s + u_acc a (+ the trunk's speed term) in +-Umax.
        terms = [(ig + k, u_g[i]), (ia + k, u_acc[i]), (i_s + 0 * k, u_f[i] * fk)]
        if i == 1:
            terms.append((iv + k, u_speed))
        base = u0[i] - u_g[i] * c[1]
        family(terms, model.Umax[i] - base)
        family([(col, -val) for col, val in terms], model.Umax[i] + base)
    A_ub, b_ub = stack_families(blocks, n, nv)
    bounds = [(model.stop_lo[1], model.stop_hi[1])] * (n + 1) + [(None, None)] * (2 * n + 1)
    bounds.append((0.0, None))
    cost = np.zeros(nv)
    cost[i_s] = -1.0
    res = linprog(
        cost,
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=A_eq,
        b_eq=np.array(b_eq),
        bounds=bounds,
        method="highs",
    )
    if res.status != 0:
        fail("largest_push_any_trunk_motion", "a solved linear program", res.message)
    x = res.x
    s = float(x[i_s])
    g_opt = x[ig : ig + n + 1]
    a_opt = np.append(x[ia : ia + n], 0.0)
    v_opt = x[iv : iv + n + 1]
    z_up = (
        np.max(lower[:, :1].T * g_opt[:, None] + lower[:, 1], axis=1)
        + k_acc * a_opt
        + z_per_N * force * s
    )
    volts = u0[1] + u_g[1] * (g_opt - c[1]) + u_f[1] * force * s + u_acc[1] * a_opt
    volts = volts + u_speed * v_opt
    return PushBound(
        float(push_duration_s),
        bool(anticipating),
        s,
        float(step_s),
        t,
        g_opt,
        v_opt,
        a_opt,
        z_up,
        volts,
    )
