"""The single-support cascade compiled with numba, for the trunk-impulse study (Caballero et
al. 2004, sec. 4): the flat-foot robot, the force sensor, the two sliding-mode controllers,
the ZMP loop and its set-point shaper, in the Drake diagram's order, in every contact mode
until a fall or lift-off.

The same fixed-step third-order Runge-Kutta as the diagram (one step per 0.9 ms sample, and a
step boundary at every 5 ms log time, where Drake's loggers cut the step), the per-step
contact check and the toe/heel witnesses with their crossing isolated by bisection.  The
set-up is :mod:`biped_zmp.simulation.single_support_fast`; ``docs/single_support.md``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from biped_zmp.simulation.kernel_compile import NUMBA_CORE
from biped_zmp.simulation.single_support_jit import single_support_jit as _jit
from biped_zmp.simulation.single_support_jit import single_support_jit_inline as _inline
from biped_zmp.simulation.single_support_jit import single_support_jit_internal as _internal
from biped_zmp.simulation.single_support_jit import single_support_jit_nrt_free as _nrt_free

__all__ = [
    "KernelConstants",
    "COMPLETED",
    "ROTATED",
    "LIFT_OFF",
    "FALLEN",
    "LOG_ROWS",
    "RESUME_HEADER",
    "RESUME_MODE_STATE",
    "WORKSPACE_ROWS",
    "evaluate",
    "shaper_step",
    "run_single_support",
]

# Module-level names: numba resolves globals, not attributes of a namespace.
_smart_joint = NUMBA_CORE.smart_joint
_sensor_rates = NUMBA_CORE.sensor_rates
_sensor_filtered = NUMBA_CORE.sensor_filtered
_sensor_zmp = NUMBA_CORE.sensor_zmp
_smc_law = NUMBA_CORE.sliding_mode_law
# The law with its scratch given (no allocation per sample).
_outer_law_into = NUMBA_CORE.outer_loop_law_into

#: How a run ended: completed, stopped at the foot's first rotation, the normal load vanished,
#: the foot rotated to the fall angle.
COMPLETED, ROTATED, LIFT_OFF, FALLEN = 0, 1, 2, 3
#: Log rows: t, true ZMP, measured ZMP, motor state (6), voltages (3), trunk reference (3),
#: push force, cells (rear, front), foot angle, mode.
LOG_ROWS = 20


class KernelConstants(NamedTuple):
    """``SingleSupportModel``'s pivots (index 0 flat, 1 toe, 2 heel) and scalars."""

    P: np.ndarray  # (3, 4, 4) sum m v_i . v_j
    Q: np.ndarray  # (3, 4, 4) sum m v_i x v_j
    Gx: np.ndarray  # (3, 4)
    Gz: np.ndarray  # (3, 4)
    V: np.ndarray  # (3, 4 bodies, 4 angles, 2) body vectors, zero where absent
    VM: np.ndarray  # (4, 4) 1.0 where a body vector exists
    PV: np.ndarray  # (3, 4, 2) push-point vectors
    PM: np.ndarray  # (4,) 1.0 where a push vector exists
    ex: np.ndarray  # (3,) pivot x (backward) [m]
    edge: np.ndarray  # (3,) pivot position along the foot (forward) [m]
    mass: np.ndarray  # (4,)
    inertia: np.ndarray  # (4,)
    Jm: np.ndarray  # (3,) rotor inertias
    ktR: np.ndarray  # (3,) k_t / R
    ke: np.ndarray  # (3,)
    b: np.ndarray  # (3,)
    umax: np.ndarray  # (3,)
    stop_lo: np.ndarray  # (3,)
    stop_hi: np.ndarray  # (3,)
    k_stop: float
    c_stop: float
    g: float
    s_rear: float
    s_front: float
    s_heel: float
    s_toe: float
    zmp_centre: float
    zmp_half: float
    weight: float
    min_load: float
    fall_angle: float


#: Scalars at the head of :func:`run_single_support`'s resume state (then the packed state
#: X and the outer loop's state).
RESUME_HEADER = 27
#: Where the plant's mode state (4) sits in the resume state.
RESUME_MODE_STATE = 20

#: Rows of :func:`evaluate`'s workspace (4 columns): 13 vectors, then M (4), W (4), M W (4),
#: the mass matrix in the mode's coordinates (4, eliminated in place) and its copy (4), and
#: cos / sin of the angle differences (4 each).
WORKSPACE_ROWS = 41


@_nrt_free
def evaluate(C, L1, L2, L3, mi, x, u0, u1, u2, push_fwd, xdot, wk):
    """The dynamics in contact mode ``mi`` (0 flat, 1 toe, 2 heel) at ``x`` (8,
    SingleSupportState order) into ``xdot``; returns ``(normal, moment, rear cell, front
    cell)``, operation for operation ``SingleSupportModel.evaluate``; ``wk``:
    (WORKSPACE_ROWS, 4) scratch, whose rows 29-32 then hold the mass matrix."""
    r, jj, kk, alpha, rate, curv, ca, sa = wk[0], wk[1], wk[2], wk[3], wk[4], wk[5], wk[6], wk[7]
    bias, tau, rhs, ydd, add = wk[8], wk[9], wk[10], wk[11], wk[12]
    Ma, W, MW, My, Mc = wk[13:17], wk[17:21], wk[21:25], wk[25:29], wk[29:33]
    cd, sd = wk[33:37], wk[37:41]
    rot = mi != 0
    o = 1 if rot else 0
    # Loop bounds read at run time: no full unrolling of the nested loops (compile time).
    nb = C.mass.shape[0]
    nm = C.Jm.shape[0]
    n = nm + o
    P, Q = C.P[mi], C.Q[mi]
    r[0], jj[0], kk[0] = _smart_joint(L1, x[1])
    r[1], jj[1], kk[1] = _smart_joint(L2, x[2])
    r[2], jj[2], kk[2] = _smart_joint(L3, x[3])
    alpha[0] = x[0] if rot else 0.0
    rate[0] = x[4] if rot else 0.0
    curv[0] = 0.0
    for i in range(nm):
        gd = x[5 + i]
        alpha[i + 1] = alpha[i] + r[i]
        rate[i + 1] = rate[i] + jj[i] * gd
        curv[i + 1] = curv[i] + kk[i] * gd * gd
    for i in range(nb):
        ca[i] = math.cos(alpha[i])
        sa[i] = math.sin(alpha[i])
        cd[i, i], sd[i, i] = 1.0, 0.0
        for j in range(i + 1, 4):
            # alpha_j - alpha_i; its negative is exact, cos even and sin odd.
            d = alpha[j] - alpha[i]
            cd[i, j] = math.cos(d)
            sd[i, j] = math.sin(d)
            cd[j, i] = cd[i, j]
            sd[j, i] = -sd[i, j]
    Fx, Fz = -push_fwd, 0.0
    for i in range(nb):
        Ma[i, i] = P[i, i] + C.inertia[i]
        for j in range(i + 1, 4):
            Ma[i, j] = cd[i, j] * P[i, j] + sd[i, j] * Q[i, j]
            Ma[j, i] = Ma[i, j]
    for i in range(nb):
        acc = 0.0
        for k in range(nb):
            acc = acc + Ma[i, k] * curv[k]
            if k != i:
                acc = acc + rate[k] * rate[k] * (cd[i, k] * Q[i, k] - sd[i, k] * P[i, k])
        acc = acc - C.g * (C.Gx[mi, i] * ca[i] + C.Gz[mi, i] * sa[i])
        if C.PM[i] > 0.0:
            vx, vz = C.PV[mi, i, 0], C.PV[mi, i, 1]
            acc = acc - ((ca[i] * vz - sa[i] * vx) * Fx + (-sa[i] * vz - ca[i] * vx) * Fz)
        bias[i] = acc
    # W: the columns d alpha / d y (the foot angle while rotating, then gamma_1..3).
    for c in range(n):
        m = c - o
        for i in range(nb):
            if m < 0:
                W[c, i] = 1.0
            else:
                W[c, i] = jj[m] if i > m else 0.0
    for i in range(nm):
        ui = min(max((u0, u1, u2)[i], -C.umax[i]), C.umax[i])
        gd = x[5 + i]
        t = C.ktR[i] * (ui - C.ke[i] * gd) - C.b[i] * gd
        g = x[1 + i]
        if g > C.stop_hi[i]:
            stop = -C.k_stop * (g - C.stop_hi[i]) - C.c_stop * gd
        elif C.stop_lo[i] > g:
            stop = -C.k_stop * (g - C.stop_lo[i]) - C.c_stop * gd
        else:
            stop = 0.0
        tau[i] = t + stop
    for i in range(nb):
        for c in range(n):
            s = 0.0
            for k in range(nb):
                s = s + Ma[i, k] * W[c, k]
            MW[i, c] = s
    for a in range(n):
        for c in range(a, n):
            s = 0.0
            for i in range(nb):
                s = s + W[a, i] * MW[i, c]
            if a == c and a >= o:
                s = s + C.Jm[a - o]
            My[a, c] = s
            My[c, a] = s
            Mc[a, c] = s
            Mc[c, a] = s
        s = 0.0
        for i in range(nb):
            s = s + W[a, i] * bias[i]
        gen = tau[a - o] if a >= o else 0.0
        rhs[a] = gen - s
    _eliminate(My, rhs, ydd, n)
    for i in range(nb):
        s = 0.0
        for c in range(n):
            s = s + W[c, i] * ydd[c]
        add[i] = s + curv[i]
    xdot[0] = rate[0] if rot else 0.0
    xdot[1], xdot[2], xdot[3] = x[5], x[6], x[7]
    xdot[4] = ydd[0] if rot else 0.0
    xdot[5], xdot[6], xdot[7] = ydd[o], ydd[o + 1], ydd[o + 2]
    # Newton-Euler of the whole robot about the sole point under the ankle.
    FX, FZ, MO = 0.0, 0.0, 0.0
    for bdy in range(nb):
        px, pz, ax, az = C.ex[mi], 0.0, 0.0, 0.0
        for k in range(nb):
            if C.VM[bdy, k] > 0.0:
                vx, vz = C.V[mi, bdy, k, 0], C.V[mi, bdy, k, 1]
                rx, rz = ca[k] * vx + sa[k] * vz, -sa[k] * vx + ca[k] * vz
                w2 = rate[k] * rate[k]
                px, pz = px + rx, pz + rz
                ax = ax + add[k] * (ca[k] * vz - sa[k] * vx) - w2 * rx
                az = az + add[k] * (-sa[k] * vz - ca[k] * vx) - w2 * rz
        fx, fz = C.mass[bdy] * ax, C.mass[bdy] * (az + C.g)
        FX, FZ = FX + fx, FZ + fz
        MO = MO + C.inertia[bdy] * add[bdy] + pz * fx - px * fz
    ex_x, ex_z = C.ex[mi], 0.0
    for k in range(nb):
        if C.PM[k] > 0.0:
            vx, vz = C.PV[mi, k, 0], C.PV[mi, k, 1]
            ex_x, ex_z = ex_x + (ca[k] * vx + sa[k] * vz), ex_z + (-sa[k] * vx + ca[k] * vz)
    normal = FZ - Fz
    MO = MO - (ex_z * Fx - ex_x * Fz)
    if rot:
        # All of the load is at the pivot edge: the lever rule between the two cells.
        front = normal * (C.edge[mi] - C.s_rear) / (C.s_front - C.s_rear)
    else:
        front = (MO - normal * C.s_rear) / (C.s_front - C.s_rear)
    return normal, MO, normal - front, front


@_internal
def _eliminate(M, b, z, n):
    # Gaussian elimination without pivoting (SPD), as the model's _solve; M and b in place.
    for k in range(n):
        inv = 1.0 / M[k, k]
        for i in range(k + 1, n):
            f = M[i, k] * inv
            for j in range(k + 1, n):
                M[i, j] = M[i, j] - f * M[k, j]
            b[i] = b[i] - f * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for j in range(k + 1, n):
            acc = acc - M[k, j] * z[j]
        z[k] = acc / M[k, k]


@_nrt_free
def shaper_step(SH, pos, speed, command_position, command_speed):
    """``shaped_reference_step`` (TrunkReferenceShaper), operation for operation; ``SH`` =
    (acceleration limit, speed limit, min, max, tracking time constant, sample period)."""
    a, vmax, lo, hi, tau, T = SH[0], SH[1], SH[2], SH[3], SH[4], SH[5]
    e = command_position - pos
    mag = min(abs(e) / tau, math.sqrt(2.0 * a * abs(e)))
    desired = command_speed + (mag if e > 0.0 else -mag)
    desired = min(max(desired, -vmax), vmax)
    to_hi = math.sqrt(2.0 * a * max(hi - pos, 0.0))
    to_lo = math.sqrt(2.0 * a * max(pos - lo, 0.0))
    desired = min(max(desired, -to_lo), to_hi)
    acc = min(max((desired - speed) / T, -a), a)
    new_pos = min(max(pos + speed * T + 0.5 * acc * T * T, lo), hi)
    return new_pos, speed + acc * T, acc


@_internal
def _push_force(PU, t):
    # PU = (impulse, start, duration, rectangular?)
    tau = (t - PU[1]) / PU[2]
    if not (0.0 <= tau <= 1.0):
        return 0.0
    if PU[3] > 0.0:
        return PU[0] / PU[2]
    return 0.5 * math.pi * PU[0] / PU[2] * math.sin(math.pi * tau)


@_inline
def _stage(C, L1, L2, L3, S, mi, X, u, f, out, wk, res):
    """Plant and estimator derivatives of the packed state ``X`` in mode ``mi`` into
    ``out``; ``res`` gets the mode's three witnesses (flat: toe margin, heel margin, load
    margin; rotating: rotation angle, fall margin, load margin), then normal, moment, rear,
    front."""
    normal, moment, rear, front = evaluate(C, L1, L2, L3, mi, X, u[0], u[1], u[2], f, out, wk)
    _sensor_rates(S, X[8:], rear, front, out[8:])
    if mi == 0:
        scale = 1.0 / (C.weight * C.zmp_half)
        res[0] = (normal * C.s_toe - moment) * scale
        res[1] = (moment - normal * C.s_heel) * scale
    else:
        res[0] = -X[0] if mi == 1 else X[0]
        res[1] = C.fall_angle - res[0]
    res[2] = (normal - C.min_load) / C.weight
    res[3], res[4], res[5], res[6] = normal, moment, rear, front


@_internal
def _next_sample(t, period):
    # Drake's next time of a periodic event (offset 0) after t (LeafSystem's
    # GetNextSampleTime: ceil, then one more period if that is not after t).
    k = math.ceil(t / period)
    nxt = k * period
    if nxt <= t:
        nxt = (k + 1.0) * period
    return nxt


@_internal
def _advance(C, L1, L2, L3, S, mi, X, u, PU, t, h, K, Xs, wk, res0, res1, Xout):
    """One RK3 step of size h from (t, X) (Drake's RungeKutta3Integrator) into ``Xout``:
    ``res0`` the witnesses at the start (with the voltages of the step), ``res1`` at the end;
    ``K`` (4, n) the stages' derivatives.  One call site of the dynamics (compile time)."""
    n = X.shape[0]
    for stage in range(4):
        if stage == 0:
            tau = t
            for i in range(n):
                Xs[i] = X[i]
        elif stage == 1:
            tau = t + 0.5 * h
            for i in range(n):
                Xs[i] = X[i] + 0.5 * h * K[0, i]
        elif stage == 2:
            tau = t + h
            for i in range(n):
                Xs[i] = X[i] + h * (2.0 * K[1, i] - K[0, i])
        else:
            tau = t + h
            for i in range(n):
                Xout[i] = X[i] + h / 6.0 * (K[0, i] + 4.0 * K[1, i] + K[2, i])
                Xs[i] = Xout[i]
        res = res0 if stage == 0 else res1
        _stage(C, L1, L2, L3, S, mi, Xs, u, _push_force(PU, tau), K[stage], wk, res)


@_internal
def _terms(FF, row, gamma1, gamma2):
    """The single-support feedforward's MotorTerms at the reference (``_Feedforward``):
    ``FF[row]`` = (psi 2x2, phi 2, grad 2x2, centres 2, holding voltages 2)."""
    d1 = gamma1 - FF[row, 10]
    d2 = gamma2 - FF[row, 11]
    acc1 = 0.0 + FF[row, 6] * d1
    acc1 = acc1 + FF[row, 7] * d2
    acc2 = 0.0 + FF[row, 8] * d1
    acc2 = acc2 + FF[row, 9] * d2
    return (
        FF[row, 0],
        FF[row, 1],
        FF[row, 2],
        FF[row, 3],
        FF[row, 4],
        0.0,
        0.0,
        FF[row, 5],
        0.0,
        0.0,
        0.0,
        0.0,
        FF[row, 12] + acc1,
        FF[row, 13] + acc2,
    )


@_internal
def _log(C, S, mi, X, u, RT, prog, ref, PU, res, t, log, r):
    """Log row ``r`` at ``t``, with the trunk reference the inner loop read (the program's
    if ``RT`` has one, else the outer loop's ``ref``); returns the next row."""
    if RT.shape[1] > 0:
        ref = prog
    f = _push_force(PU, t)
    rf, ff = _sensor_filtered(S, X[8:])
    zmp, _ = _sensor_zmp(S, rf, ff, X[8 + 2 * S.n])
    log[0, r] = t
    log[1, r] = (res[4] / res[3] - C.zmp_centre) / C.zmp_half
    log[2, r] = zmp
    for i in range(3):
        log[3 + i, r] = X[1 + i]
        log[6 + i, r] = X[5 + i]
        log[9 + i, r] = u[i]
        log[12 + i, r] = ref[i]
    log[15, r] = f
    log[16, r], log[17, r] = res[5], res[6]
    log[18, r] = X[0]
    log[19, r] = (0.0, 1.0, -1.0)[mi]
    return r + 1


@_internal
def _land(X, wk):
    """A rotating foot lands flat (``SingleSupportModel.landing_impact``): ``X`` in place,
    with the mass matrix that :func:`evaluate`'s last call at ``X`` left in ``wk``."""
    M = wk[29:33]
    b = wk[10]
    z = wk[11]
    b[0], b[1], b[2], b[3] = 1.0, 0.0, 0.0, 0.0
    _eliminate(M, b, z, M.shape[0])
    impulse = -X[4] / z[0]
    X[0] = 0.0
    X[4] = 0.0
    for i in range(3):
        X[5 + i] = X[5 + i] + z[1 + i] * impulse


@_jit
def run_single_support(
    C, L1, L2, L3, S, G, FF, O, SH, loop, PU, X0, duration, log, mode_state, RT, rt_step, RS
):
    """The cascade from ``X0`` (plant 8 + estimator, flat foot) for ``duration`` seconds;
    writes the log at the log times and ``mode_state`` (the plant's [mode, time of the last
    switch, switches, time of the first switch]); returns ``(rows, status)``.

    ``G``: the sliding-mode law's constants (both controllers); ``FF`` (2, 14): their
    feedforward (:func:`_terms`), row 0 the (ankle, trunk) controller, row 1 the swing hip on
    its first channel; ``O``: the outer loop's law constants; ``SH``: the shaper's
    (:func:`shaper_step`); ``loop`` = (T, log period, closed, shaper on, error sign, ZMP
    reference, ankle centre, trunk initial, swing centre, initial region, isolation [s],
    stop at the first rotation); ``PU`` the push (:func:`_push_force`).  ``RT`` (3, m): a
    trunk reference program (position, speed, acceleration at ``k rt_step``, the
    acceleration held to the next entry) that the inner loop reads at each sample in place
    of the outer loop's set point (m = 0: none), or added to it (``loop[12]`` > 0: additive,
    the ZMP loop closed).  ``RS`` (:data:`RESUME_HEADER` + n + O.n): the loop's whole state,
    written at the end of the run; a run whose ``RS[0]`` is 1 starts from it (a chunk of a
    longer run: the log's rows then start at 0 and the run ends at time ``duration``).
    """
    T, log_period, closed, shaped = loop[0], loop[1], loop[2] > 0.0, loop[3] > 0.0
    sign, zref, c_ank, g0, c_sw = loop[4], loop[5], loop[6], loop[7], loop[8]
    isolation, stop_on_rotation, additive = loop[10], loop[11] > 0.0, loop[12] > 0.0
    n = X0.shape[0]
    X = X0.copy()
    Xn = np.empty(n)
    Xs = np.empty(n)
    K = np.empty((4, n))
    wk = np.empty((WORKSPACE_ROWS, 4))
    res0 = np.empty(7)
    res1 = np.empty(7)
    u = np.zeros(3)
    ref = np.array([g0, 0.0, 0.0])  # the trunk reference the inner loop reads
    prog = np.array([g0, 0.0, 0.0])  # the program's reference at the last sample
    # The outer loop's output and internal state, the shaper's state.
    tg, ts = g0, 0.0
    active = int(loop[9])
    xr = np.zeros(O.n)
    x_next = np.zeros(O.n)
    work = np.empty(O.m)
    sp, ss, sa = g0, 0.0, 0.0
    mode_state[0], mode_state[1], mode_state[2], mode_state[3] = 0.0, 0.0, 0.0, -1.0
    # The mode index from data, not a literal 0: one compiled specialisation of the dynamics.
    mi = int(mode_state[0])
    t = 0.0
    sample_at = 0.0
    status = COMPLETED
    # Counters and indices from data, not literals: one compiled specialisation each.
    rows = int(mode_state[2])
    smc_main, smc_swing = rows, rows + 1
    fresh = True  # the witnesses at (t, X) are to be evaluated (start, or a mode change)
    deciding = False  # a landing's contact mode is to be chosen
    stopping = False  # the first rotation ends the run
    log_now = True
    resumed = RS[0] > 0.0
    if resumed:
        t, sample_at, mi = RS[1], RS[2], int(RS[3])
        fresh, deciding, stopping, log_now = RS[4] > 0.0, RS[5] > 0.0, RS[6] > 0.0, RS[7] > 0.0
        for i in range(3):
            u[i], ref[i] = RS[8 + i], RS[11 + i]
        tg, ts, active = RS[14], RS[15], int(RS[16])
        sp, ss, sa = RS[17], RS[18], RS[19]
        for i in range(4):
            mode_state[i] = RS[20 + i]
        for i in range(3):
            prog[i] = RS[24 + i]
        for i in range(n):
            X[i] = RS[RESUME_HEADER + i]
        for i in range(O.n):
            xr[i] = RS[RESUME_HEADER + n + i]
        # The witnesses (and the mass matrix a landing reads) at (t, X) with the held
        # voltages: what the last step of the chunk before ended with.
        fresh = True
    while True:
        if fresh:
            # The witnesses at (t, X) after a mode change (or at the start).
            _advance(C, L1, L2, L3, S, mi, X, u, PU, t, 0.0, K, Xs, wk, res1, res0, Xn)
            fresh = False
            if deciding:
                # After a landing: the mode the contact conditions choose
                # (SingleSupportModel.contact_mode, on the flat foot's margins).
                deciding = False
                toe, heel = res1[0], res1[1]
                mi = 1 if (toe < 0.0 and toe <= heel) else (2 if heel < 0.0 else 0)
                _switch(mode_state, mi, t)
                if mi != 0:
                    fresh = True
                    continue
        if log_now:
            # The loggers publish at the end of a step that lands on a log time, after its
            # events (and at the initial time, the voltages still zero).
            rows = _log(C, S, mi, X, u, RT, prog, ref, PU, res1, t, log, rows)
            log_now = False
        # The per-step contact check, before this instant's discrete updates, with the held
        # voltages (the witnesses at the end of the last step, whose mass matrix is in wk).
        if mi == 0 and (res1[0] < 0.0 or res1[1] < 0.0):
            mi = 1 if res1[0] < res1[1] else 2
            _switch(mode_state, mi, t)
            fresh = True
            stopping = stop_on_rotation
            continue
        if (X[0] > 0.0 and mi == 1) or (X[0] < 0.0 and mi == 2):
            _land(X, wk)
            mi, fresh, deciding = 0, True, True
            continue
        if t == sample_at:
            # Discrete updates at t, every one from the pre-update values.
            rf, ff = _sensor_filtered(S, X[8:])
            zmp, _ = _sensor_zmp(S, rf, ff, X[8 + 2 * S.n])
            ntg, nts, nact = tg, ts, active
            if closed:
                e = sign * (zref - zmp)
                ntg, nts, nact = _outer_law_into(O, t, tg, ts, active, 0.0, e, xr, x_next, work)
                for i in range(O.n):
                    xr[i] = x_next[i]
            rg, rs, ra = ref[0], ref[1], ref[2]
            if RT.shape[1] > 0:
                # The program's entry at or before t, advanced with its held acceleration.
                kr = min(int(math.floor(t / rt_step + 1e-9)), RT.shape[1] - 1)
                tr = t - kr * rt_step
                pg = RT[0, kr] + RT[1, kr] * tr + 0.5 * RT[2, kr] * tr * tr
                ps = RT[1, kr] + RT[2, kr] * tr
                pa = RT[2, kr]
                if additive:
                    rg, rs, ra = rg + pg, rs + ps, ra + pa
                else:
                    rg, rs, ra = pg, ps, pa
            terms = _terms(FF, smc_main, c_ank, rg)
            v0, v1, _, _ = _smc_law(G, terms, c_ank, rg, 0.0, rs, 0.0, ra, X[1], X[2], X[5], X[6])
            terms = _terms(FF, smc_swing, c_sw, 0.0)
            v2, _, _, _ = _smc_law(G, terms, c_sw, 0.0, 0.0, 0.0, 0.0, 0.0, X[3], 0.0, X[7], 0.0)
            u[0], u[1], u[2] = v0, v1, v2
            if closed and shaped:
                sp, ss, sa = shaper_step(SH, sp, ss, tg, ts)
                ref[0], ref[1], ref[2] = sp, ss, sa
            else:
                ref[0], ref[1], ref[2] = ntg, nts, 0.0
            if RT.shape[1] > 0:
                # The log's trunk reference: what the inner loop read (the program's).
                prog[0], prog[1], prog[2] = rg, rs, ra
            tg, ts, active = ntg, nts, nact
        # The step: to the next sample, log time or the end, whichever comes first.  A
        # witness that goes from > 0 to <= 0 in it is isolated by bisection on one step from
        # t, as Drake's Simulator does; its event happens there and the step resumes.
        ns = _next_sample(t, T)
        nl = _next_sample(t, log_period)
        t_end = min(ns, nl, duration)
        h = t_end - t
        lo, hi, trial, isolating = 0.0, h, h, False
        while True:
            _advance(C, L1, L2, L3, S, mi, X, u, PU, t, trial, K, Xs, wk, res0, res1, Xn)
            crossed = False
            for w in range(3):
                if res0[w] > 0.0 and res1[w] <= 0.0:
                    crossed = True
            if not isolating:
                if not crossed:
                    break
                isolating = True
            elif trial == hi and hi - lo <= isolation:
                break
            elif crossed:
                hi = trial
            else:
                lo = trial
            trial = hi if hi - lo <= isolation else 0.5 * (lo + hi)
        for i in range(n):
            X[i] = Xn[i]
        # The publishes at the end of the step come before its witness's update (Drake
        # handles that at the start of the next step): a step integrated with the foot
        # rotating ends a run that stops on rotation (the diagram's RotationStop).
        stop_now = stopping and mi != 0
        if isolating:
            t = t_end if hi == h else t + hi
            if res0[2] > 0.0 and res1[2] <= 0.0:
                status = LIFT_OFF
                break
            if stop_now:
                status = ROTATED
                break
            if mi == 0:
                # The centre of pressure reached an edge: the foot rotates about it.
                mi = 1 if res1[0] <= res1[1] else 2
                _switch(mode_state, mi, t)
                X[0] = 0.0
                X[4] = 0.0
                stopping = stop_on_rotation
            elif res0[1] > 0.0 and res1[1] <= 0.0:
                status = FALLEN
                break
            else:
                _land(X, wk)
                mi, deciding = 0, True
            fresh = True
        else:
            t = t_end
        if t == ns:
            sample_at = ns
        if t == nl:
            log_now = True
        if t >= duration or stop_now:
            # AdvanceTo returns here: no per-step check at the end time.
            if log_now and not fresh:
                rows = _log(C, S, mi, X, u, RT, prog, ref, PU, res1, t, log, rows)
            if stop_now:
                status = ROTATED
            break
    RS[0], RS[1], RS[2], RS[3] = 1.0, t, sample_at, float(mi)
    RS[4], RS[5] = 1.0 if fresh else 0.0, 1.0 if deciding else 0.0
    # A log time at the end was logged above unless a mode change was pending.
    RS[6], RS[7] = 1.0 if stopping else 0.0, 1.0 if (log_now and fresh) else 0.0
    for i in range(3):
        RS[8 + i], RS[11 + i] = u[i], ref[i]
    RS[14], RS[15], RS[16] = tg, ts, float(active)
    RS[17], RS[18], RS[19] = sp, ss, sa
    for i in range(4):
        RS[20 + i] = mode_state[i]
    for i in range(3):
        RS[24 + i] = prog[i]
    for i in range(n):
        RS[RESUME_HEADER + i] = X[i]
    for i in range(O.n):
        RS[RESUME_HEADER + n + i] = xr[i]
    return rows, status


@_internal
def _switch(mode_state, mi, t):
    # SingleSupportPlant._set_mode: the mode, this time, one more switch, the first's time.
    first = mode_state[3] if mode_state[2] > 0.0 else t
    mode_state[0] = (0.0, 1.0, -1.0)[mi]
    mode_state[1] = t
    mode_state[2] = mode_state[2] + 1.0
    mode_state[3] = first
