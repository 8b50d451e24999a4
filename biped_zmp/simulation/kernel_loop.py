"""The closed loop compiled with numba: one cascade run in one compiled function.

The sampled updates in the Drake diagram's order (every update reads the pre-update values),
one third-order Runge-Kutta step per 0.9 ms sample, load-cell faults, per-copy load-cell noise,
per-sample tipping and non-finite stops, and the log.  The set-up is
:mod:`biped_zmp.simulation.kernel_setup`; the Python entry points are
:mod:`biped_zmp.simulation.kernel`.
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

from biped_zmp.simulation.kernel_compile import NUMBA_CORE
from biped_zmp.simulation.kernel_compile import kernel_jit_inline as _inline
from biped_zmp.simulation.kernel_compile import kernel_jit_nrt_free as _nrt_free
from biped_zmp.simulation.kernel_compile import kernel_jit_nrt_free_inline as _nrt_free_inline
from biped_zmp.simulation.kernel_log import COMPLETED, NUMERICAL, TIPPED
from biped_zmp.simulation.kernel_outer import outer_loop_step
from biped_zmp.simulation.kernel_sources import (
    STUCK,
    ankle_reference,
    faulty_readings,
    foot_loads,
    platform_motion,
)

__all__ = ["run_loop"]

# Module-level names: numba resolves globals, not attributes of a namespace.
_prototype_tilted = NUMBA_CORE.prototype_tilted
_sensor_filtered = NUMBA_CORE.sensor_filtered
_sensor_zmp = NUMBA_CORE.sensor_zmp
_sensor_rates = NUMBA_CORE.sensor_rates
_ankle_trig = NUMBA_CORE.ankle_motor_trig
_motor_terms_at = NUMBA_CORE.estimated_motor_terms_at
_smc_law = NUMBA_CORE.sliding_mode_law


@_inline
def _tilt_trig(alpha):
    """(cos, sin) of the platform tilt: (1, alpha) on a level platform, the same numbers as
    libm's (sin keeps a zero's sign) without its call (three per sample)."""
    if alpha == 0.0:
        return 1.0, alpha
    return math.cos(alpha), math.sin(alpha)


@_inline
def _derivatives(P, S, X, u1, u2, platform, loads, noise_rear, noise_front, out, row, fault):
    """Plant and estimator derivatives of the packed state into row ``row`` of ``out``; the
    plant's outputs (core.PLANT_OUTPUTS).  ``fault``: (faults, noise, stuck, T, t) of
    :func:`faulty_readings` (no faults: an empty table)."""
    ca, sa = _tilt_trig(platform[0])
    y = _prototype_tilted(P, (X[0], X[1], X[2], X[3], X[4], X[5], X[6], X[7]), (u1, u2),
                          platform, ca, sa, loads, True)  # fmt: skip
    for i in range(8):
        out[row, i] = y[i]
    rear, front = y[10], y[11]
    if fault[0].shape[0]:
        rear, front = faulty_readings(fault[0], fault[1], fault[2], fault[3], fault[4], rear, front)
    _sensor_rates(S, X[8:], rear + noise_rear, front + noise_front, out[row, 8:])
    return y


@_nrt_free_inline
def _finite_code(X, n_plant, y, zmp, u1, u2, p1, p2, tg, ts, ta, fr, ff):
    """0 when every watched signal is finite, else the code of the first bad one (``fr``,
    ``ff``: the readings after the faults)."""
    for i in range(n_plant):
        if not math.isfinite(X[i]):
            return 1
    if not (math.isfinite(y[10]) and math.isfinite(y[11])):
        return 2
    if not (math.isfinite(fr) and math.isfinite(ff)):
        return 8
    if not math.isfinite(zmp):
        return 3
    if not (math.isfinite(u1) and math.isfinite(u2)):
        return 4
    if not (math.isfinite(p1) and math.isfinite(p2)):
        return 5
    if not (math.isfinite(tg) and math.isfinite(ts) and math.isfinite(ta)):
        return 6
    for i in range(n_plant, X.shape[0]):
        if not math.isfinite(X[i]):
            return 7
    return 0


@_nrt_free_inline
def _tipping_code(rear, front, s_rear, s_front, centre, half, zmp_limit, min_load):
    """TippingMonitor's margins at the cells (rear, front): 0 while supported, else the
    cause (1 toe, 2 heel, 3 lift-off)."""
    load = rear + front
    m_load = (load - min_load) * (1.0 / max(min_load, 1.0))
    if load <= 0.0 or not math.isfinite(load):
        m_toe, m_heel = math.inf, math.inf
    else:
        zmp = ((rear * s_rear + front * s_front) / load - centre) / half
        if not math.isfinite(zmp):
            m_toe, m_heel = math.inf, math.inf
        else:
            m_toe, m_heel = zmp_limit - zmp, zmp + zmp_limit
    m = min(m_toe, m_heel, m_load)
    if not math.isfinite(m) or m > 0.0:
        return 0
    if m_toe <= m_heel and m_toe <= m_load:
        return 1
    if m_heel <= m_load:
        return 2
    return 3


# Python's for a call from Python (numpy allocates the scratch, the compiled sample loop runs
# on it), numba's in a compiled caller (the batch's threads): the same scratch either way.  A
# compiled entry point of its own would link the sample loop's code into a second module and
# optimise and emit it again (about a sixth of the loop's cold compile).
@register_jitable(error_model="numpy", no_cfunc_wrapper=True)
def run_loop(
    P,
    S,
    G,
    E,
    O,
    n_reg,
    loop,
    profiles,
    spline,
    loads,
    ankle,
    excite,
    faults,
    fault_noise,
    X0,
    trunk0,
    active0,
    steps,
    log_every,
    noise_std,
    seed,
    tipping,
    guard,
    log,
):
    """The closed loop for ``steps`` samples; writes the log rows and returns
    ``(rows, status, stop_sample, cause, signal)``.

    ``loop`` = (T, error sign, K_FF, ZMP reference, closed loop, backward-difference
    acceleration); ``excite`` = (on, centre, amplitude, frequency [rad/s]): the trunk set
    point ``centre + A sin(w t)`` read at each sample, as a sinusoidal source (the
    identification experiment, outer loop off); ``tipping`` = (on, zmp limit, min load,
    s_rear, s_front, centre, half).  Log columns: t, zmp, true_zmp, state (8), u (2), phi (2),
    trunk (3), active, valid, cells (2).

    Allocates the loop's scratch and runs :func:`_sample_loop`, which allocates nothing and
    runs without numba's reference counts; callable from Python and from compiled code.
    """
    n_x = X0.shape[0]
    # The state, the three RK3 stage derivatives (rows) and the stage state.
    X = X0.copy()
    K = np.empty((3, n_x))
    Xs = np.empty(n_x)
    # The regulators' stacked state, its next value, and the law's scratch.
    xr = np.zeros(n_reg)
    x_next = np.zeros(n_reg)
    work = np.zeros(max(n_reg, 1))
    # Stuck faults: (value, latched) per slot, latched at the fault's first sample.
    stuck = np.zeros(2 * faults.shape[0] + 2)
    return _sample_loop(
        P, S, G, E, O, loop, profiles, spline, loads, ankle, excite, faults, fault_noise,
        trunk0, active0, steps, log_every, noise_std, seed, tipping, guard, log, X, K, Xs, xr,
        x_next, work, stuck,
    )  # fmt: skip


@_nrt_free
def _sample_loop(
    P, S, G, E, O, loop, profiles, spline, loads, ankle, excite, faults, fault_noise, trunk0,
    active0, steps, log_every, noise_std, seed, tipping, guard, log, X, K, Xs, xr, x_next,
    work, stuck,
):  # fmt: skip
    """:func:`run_loop`'s samples on its scratch (``X`` the state from the initial one)."""
    T, sign, k_ff, zmp_ref, closed, accel = loop
    n_plant = 8
    nf = S.n
    n_x = X.shape[0]
    u1, u2, p1, p2 = 0.0, 0.0, 0.0, 0.0
    nu1, nu2, np1, np2 = 0.0, 0.0, 0.0, 0.0
    tg, ts, ta = trunk0, 0.0, 0.0
    ng, ns, na = trunk0, 0.0, 0.0
    active = active0
    nactive = active0
    noise_rear, noise_front = 0.0, 0.0
    if noise_std > 0.0:
        np.random.seed(seed)
    # The estimated model's ankle terms, kept while the ankle reference holds still (NaN:
    # none yet).
    ank_gamma, ank_s, ank_c, ank_g = math.nan, 0.0, 0.0, 0.0
    rows = 0
    status, stop, cause, signal = COMPLETED, steps, 0, 0
    h = 0.5 * T
    h6 = T / 6
    done = False
    countdown = 0
    for k in range(steps + 1):
        t = k * T
        ank = ankle_reference(ankle, t)
        if excite[0]:
            wt = excite[3] * t
            sw = math.sin(wt)
            tg = excite[2] * sw + excite[1]
            ts = excite[2] * excite[3] * math.cos(wt)
            ta = -excite[2] * excite[3] * excite[3] * sw
        rear_f, front_f = _sensor_filtered(S, X[n_plant:])
        zmp, valid = _sensor_zmp(S, rear_f, front_f, X[n_plant + 2 * nf])
        # The log's decimation as a countdown (no integer division per sample).
        log_now = countdown == 0
        countdown = log_every - 1 if log_now else countdown - 1
        last = k == steps
        if not last:
            # Discrete updates at t, all from the pre-update values (Drake's semantics).
            if noise_std > 0.0:
                noise_rear = noise_std * np.random.standard_normal()
                noise_front = noise_std * np.random.standard_normal()
            if ank[0] != ank_gamma:
                ank_gamma = ank[0]
                ank_s, ank_c, ank_g = _ankle_trig(E, ank_gamma)
            terms = _motor_terms_at(E, ank_s, ank_c, ank_g, tg)
            nu1, nu2, np1, np2 = _smc_law(
                G, terms, ank[0], tg, ank[1], ts, ank[2], ta, X[0], X[1], X[4], X[5]
            )
            ng, ns, na, nactive = tg, ts, ta, active
            if closed:
                ng, ns, na, nactive = outer_loop_step(
                    O, xr, x_next, work, t, T, sign, k_ff, zmp_ref, accel, zmp, ank[1], tg, ts,
                    active,
                )  # fmt: skip
        else:
            # The last sample only logs: its plant outputs at the held voltage.
            nu1, nu2 = u1, u2
        # One RK3 step, its stages in one place (one copy of the plant in the compiled
        # loop): at (x, t) with the new voltage, (x + h k1, t + h), (x + T (2 k2 - k1), t + T).
        for stage in range(3):
            if stage == 0:
                t_s = t
                for i in range(n_x):
                    Xs[i] = X[i]
            elif stage == 1:
                t_s = t + h
                for i in range(n_x):
                    Xs[i] = X[i] + h * K[0, i]
            else:
                t_s = t + T
                for i in range(n_x):
                    Xs[i] = X[i] + T * (2 * K[1, i] - K[0, i])
            plat_s = platform_motion(profiles, spline, t_s)
            ld_s = foot_loads(loads, t_s)
            y_s = _derivatives(
                P, S, Xs, nu1, nu2, plat_s, ld_s, noise_rear, noise_front, K, stage,
                (faults, fault_noise, stuck, T, t_s),
            )  # fmt: skip
            if stage > 0:
                continue
            # The first stage's cells and true ZMP (which do not depend on u) are the
            # logged and monitored ones.
            y, plat, ld = y_s, plat_s, ld_s
            # The readings after the faults at (x, t), before this instant's latch (the
            # guard's view).  A stuck fault latches the reading at its first sample, which
            # the first stage has already seen unchanged (the same value).
            fr, ff = y[10], y[11]
            if faults.shape[0]:
                fr, ff = faulty_readings(faults, fault_noise, stuck, T, t, fr, ff)
                for i in range(faults.shape[0]):
                    if faults[i, 1] == STUCK and faults[i, 2] == t:
                        slot = int(faults[i, 7])
                        stuck[2 * slot] = y[10] if faults[i, 0] == 0.0 else y[11]
                        stuck[2 * slot + 1] = 1.0
            bad = (
                _finite_code(X, n_plant, y, zmp, u1, u2, p1, p2, tg, ts, ta, fr, ff) if guard else 0
            )
            tip = 0
            if tipping[0] and bad == 0:
                tip = _tipping_code(
                    y[10], y[11], tipping[3], tipping[4], tipping[5], tipping[6], tipping[1],
                    tipping[2],
                )  # fmt: skip
            if log_now or bad or tip:
                # Column-major (signal, sample): each signal's samples are contiguous.
                r = rows
                log[0, r] = t
                log[1, r] = zmp
                log[2, r] = y[14]
                for i in range(8):
                    log[3 + i, r] = X[i]
                log[11, r], log[12, r], log[13, r], log[14, r] = u1, u2, p1, p2
                log[15, r], log[16, r], log[17, r] = tg, ts, ta
                log[18, r] = active
                log[19, r] = valid
                log[20, r], log[21, r] = y[10], y[11]
                log[22, r], log[23, r], log[24, r] = plat[0], plat[1], plat[2]
                log[25, r], log[26, r], log[27, r], log[28, r] = ld[0], ld[1], ld[2], ld[3]
                log[29, r], log[30, r], log[31, r] = ank[0], ank[1], ank[2]
                rows += 1
            if bad:
                status, stop, cause, signal = NUMERICAL, k, 4, bad
                done = True
            elif tip:
                status, stop, cause = TIPPED, k, tip
                done = True
            elif last:
                done = True
            if done:
                break
            u1, u2, p1, p2 = nu1, nu2, np1, np2
            tg, ts, ta, active = ng, ns, na, nactive
        if done:
            break
        for i in range(n_x):
            X[i] = X[i] + h6 * (K[0, i] + 4 * K[1, i] + K[2, i])
    return rows, status, stop, cause, signal
