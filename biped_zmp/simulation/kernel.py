"""The closed loop compiled with numba: one cascade run in one compiled function.

The same float core as the Drake systems (:mod:`biped_zmp.model.core`, the sliding-mode law
of :mod:`biped_zmp.controllers.inner_loop`, the outer-loop law of
:mod:`biped_zmp.controllers.zmp_controller`), rebound to numba's math and compiled with
``cache=True``; the platform, foot-load and ankle sources; per-copy load-cell noise; the
sampled updates in the batch path's order (:mod:`biped_zmp.simulation.batch`) with one
third-order Runge-Kutta step per 0.9 ms sample; load-cell faults; per-sample tipping and
non-finite stops.  :func:`simulate_kernel` runs a
:class:`~biped_zmp.simulation.cascade.CascadeConfig` and returns a :class:`KernelLog`
(:func:`simulate_cascade_kernel`: a ``CascadeLog``); :func:`kernel_benchmark` measures it.  What is covered, the timings and
the agreement with the Drake diagram: ``docs/kernel.md``.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import control
import numba
import numpy as np
from numba.core import caching

from biped_zmp.controllers import inner_loop, zmp_controller
from biped_zmp.controllers.inner_loop import (
    estimated_model_constants,
    sliding_mode_constants,
)
from biped_zmp.model import core, disturbances
from biped_zmp.model.disturbances import (
    FootLoad,
    PlatformProfile,
    PlatformSinusoid,
    PlatformStep,
)
from biped_zmp.model.plant import plant_constants
from biped_zmp.model.prototype import resting_point
from biped_zmp.model.sensor_faults import LOAD_CELL_FAULT_KINDS
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator, sensor_constants
from biped_zmp.paper.estimated_model import EstimatedMotorModel
from biped_zmp.simulation.cascade import (
    CascadeConfig,
    CascadeLog,
    default_outer_loop_params,
    outer_loop_controller,
)
from biped_zmp.simulation.monitors import RunOutcome, TippingParams
from biped_zmp.util.scalar import rebind
from biped_zmp.util.validation import check_number, check_positive, fail

__all__ = [
    "NUMBA_MATH",
    "NUMBA_CORE",
    "KERNEL_SIGNALS",
    "KernelLog",
    "kernel_inputs",
    "run_kernel",
    "simulate_kernel",
    "simulate_cascade_kernel",
    "compile_kernel",
    "regulator_key",
    "kernel_benchmark",
]


# ------------------------------------------------------------------ the numba cache
def _package_sources() -> list:
    root = Path(__file__).resolve().parents[1]
    return [
        root / "util" / "scalar.py",
        root / "model" / "core.py",
        root / "model" / "disturbances.py",
        root / "controllers" / "inner_loop.py",
        root / "controllers" / "zmp_controller.py",
        Path(__file__).resolve(),
    ]


def _sources_stamp() -> str:
    digest = hashlib.sha256()
    for path in _package_sources():
        digest.update(path.read_bytes())
    return digest.hexdigest()


_KERNEL_FILES = {str(p) for p in _package_sources()}
_STAMP = _sources_stamp()


class _StampMixin:
    # Numba stamps a cached function with its own file only; the compiled loop inlines the
    # cores of five other files, so every one of them goes into the stamp.
    def get_source_stamp(self):
        return _STAMP

    @classmethod
    def from_function(cls, py_func, py_file):
        if str(Path(py_file).resolve()) not in _KERNEL_FILES:
            return None
        return super().from_function(py_func, py_file)


class _UserProvidedLocator(_StampMixin, caching.UserProvidedCacheLocator):
    pass


class _InTreeLocator(_StampMixin, caching.InTreeCacheLocator):
    pass


class _UserWideLocator(_StampMixin, caching.UserWideCacheLocator):
    pass


for _locator in (_UserWideLocator, _InTreeLocator, _UserProvidedLocator):
    if _locator not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, _locator)

_jit = numba.njit(cache=True)


# ------------------------------------------------------------------ numba's math
@_jit
def _fmin(a, b):
    # Python's min(a, b): the first unless the second is smaller.
    return b if b < a else a


@_jit
def _fmax(a, b):
    return b if b > a else a


@_jit
def _where_greater(a, b, then_value, else_value):
    return then_value if a > b else else_value


@_jit
def _all_zero(x):
    return x == 0.0


#: The names a float core takes from its backend, compiled by numba.
NUMBA_MATH = {
    "sin": math.sin,
    "cos": math.cos,
    "sqrt": math.sqrt,
    "atan2": math.atan2,
    "fmin": _fmin,
    "fmax": _fmax,
    "where_greater": _where_greater,
    "all_zero": _all_zero,
}
#: Every core function of the cascade compiled by numba (``cache=True``).
NUMBA_CORE = rebind(
    core.CORE_FUNCTIONS + inner_loop.CORE_FUNCTIONS + zmp_controller.CORE_FUNCTIONS,
    NUMBA_MATH,
    wrap=_jit,
)

# Module-level names: numba resolves globals, not attributes of a namespace.
_prototype = NUMBA_CORE.prototype
_sensor_filtered = NUMBA_CORE.sensor_filtered
_sensor_zmp = NUMBA_CORE.sensor_zmp
_sensor_rates = NUMBA_CORE.sensor_rates
_motor_terms = NUMBA_CORE.estimated_motor_terms
_smc_law = NUMBA_CORE.sliding_mode_law
_outer_law = NUMBA_CORE.outer_loop_law

# Platform profile kinds (rows of the profile table).
_STEP, _SINUSOID, _PROFILE = 0, 1, 2
# Load-cell fault kinds (biped_zmp.model.sensor_faults.LOAD_CELL_FAULT_KINDS, in its order).
_DROPOUT, _STUCK, _SATURATE, _BURST, _NON_FINITE = range(5)
# Outcome codes.
_COMPLETED, _TIPPED, _NUMERICAL = 0, 1, 2
_CAUSES = ("", "toe_edge", "heel_edge", "lift_off", "non_finite")
_SIGNALS = (
    "",
    "biped_plant.state",
    "biped_plant.load_cell_forces",
    "force_sensor_zmp_estimator.zmp",
    "sliding_mode_controller.motor_voltage_V",
    "sliding_mode_controller.sliding_variables",
    "zmp_hinf_controller.trunk_motor_reference",
    "force_sensor_zmp_estimator.state",
    "load_cell_fault_injector.faulty_load_cell_forces",
)


# ------------------------------------------------------------------ sources
# The sources' arithmetic is the model's own functions, compiled.
_sinusoid_with_fade_in = _jit(disturbances.sinusoid_with_fade_in)
_platform_step = _jit(disturbances.platform_step_value)
# foot_load_fraction calls the module's _rise: both copied with _rise bound to its compiled
# copy (numba calls compiled functions only).
_foot_load_fraction = rebind(
    [disturbances._rise, disturbances.foot_load_fraction], {}, wrap=_jit
).foot_load_fraction


@_jit
def _spline(spline, first, segments, t):
    """PlatformProfile: its cubic (rows of ``spline`` from ``first``: segment start, then the
    coefficients of 1, dt, dt^2, dt^3; the row after the last segment holds the end time and
    tilt): held at the last tilt (at rest) from the end time on; before the first time the
    cubic at that time, as Drake's PiecewisePolynomial clamps its argument."""
    end = first + segments
    if t >= spline[end, 0]:
        return spline[end, 1], 0.0, 0.0
    t = max(t, spline[first, 0])
    i = first
    while i + 1 < end and t >= spline[i + 1, 0]:
        i += 1
    dt = t - spline[i, 0]
    a0, a1, a2, a3 = spline[i, 1], spline[i, 2], spline[i, 3], spline[i, 4]
    return (
        a0 + dt * (a1 + dt * (a2 + dt * a3)),
        a1 + dt * (2.0 * a2 + dt * 3.0 * a3),
        2.0 * a2 + dt * 6.0 * a3,
    )


@_jit
def _platform_motion(profiles, spline, t):
    """PlatformMotionSource: the sum of the profiles (rows: kind, amplitude, start, rise time
    or frequency; for a PlatformProfile: kind, first row in ``spline``, segments), in their
    order."""
    p0, p1, p2 = 0.0, 0.0, 0.0
    for i in range(profiles.shape[0]):
        if profiles[i, 0] == _STEP:
            v = _platform_step(t, profiles[i, 1], profiles[i, 2], profiles[i, 3])
        elif profiles[i, 0] == _SINUSOID:
            v = _sinusoid_with_fade_in(t, profiles[i, 1], profiles[i, 3], profiles[i, 2])
        else:
            v = _spline(spline, int(profiles[i, 1]), int(profiles[i, 2]), t)
        p0 += v[0]
        p1 += v[1]
        p2 += v[2]
    return p0, p1, p2


@_jit
def _foot_loads(loads, t):
    """FootLoadSource: the loads on the foot (rows: mass, position, place, remove, placement
    duration, placement shape code) in the plant's two slots, each with the fraction of its
    mass on the foot."""
    m1, s1, m2, s2 = 0.0, 0.0, 0.0, 0.0
    slot = 0
    for i in range(loads.shape[0]):
        fraction = _foot_load_fraction(t, loads[i, 2], loads[i, 3], loads[i, 4], int(loads[i, 5]))
        if fraction > 0.0:
            if slot == 0:
                m1, s1 = fraction * loads[i, 0], loads[i, 1]
            else:
                m2, s2 = fraction * loads[i, 0], loads[i, 1]
            slot += 1
    return m1, s1, m2, s2


@_jit
def _ankle_reference(ankle, t):
    """AnkleReferenceSource: centre plus the faded-in sinusoid (centre, amplitude,
    frequency, start)."""
    y = _sinusoid_with_fade_in(t, ankle[1], ankle[2], ankle[3])
    return ankle[0] + y[0], y[1], y[2]


@_jit
def _faulty(faults, fault_noise, stuck, T, t, rear, front):
    """LoadCellFaultInjector: the readings (rear, front) at ``t`` with every active fault
    applied in list order (rows: cell, kind, start, end, rail, noise offset, noise samples,
    stuck slot; starts and ends on the sample grid)."""
    for i in range(faults.shape[0]):
        t0, t1 = faults[i, 2], faults[i, 3]
        if not (t0 <= t < t1):
            continue
        kind = faults[i, 1]
        y = rear if faults[i, 0] == 0.0 else front
        if kind == _DROPOUT:
            y = 0.0
        elif kind == _STUCK:
            slot = int(faults[i, 7])
            if stuck[2 * slot + 1] > 0.5:
                y = stuck[2 * slot]
        elif kind == _SATURATE:
            y = min(max(y, -faults[i, 4]), faults[i, 4])
        elif kind == _BURST:
            s = (t - t0) / T
            k = int(s)
            w = s - k
            base, n = int(faults[i, 5]), int(faults[i, 6])
            y += (1.0 - w) * fault_noise[base + k] + w * fault_noise[base + min(k + 1, n - 1)]
        else:
            y = math.nan
        if faults[i, 0] == 0.0:
            rear = y
        else:
            front = y
    return rear, front


# ------------------------------------------------------------------ the loop
@_jit
def _derivatives(P, S, X, u1, u2, platform, loads, noise_rear, noise_front, out, fault):
    """Plant and estimator derivatives of the packed state into ``out``; the plant's
    outputs (core.PLANT_OUTPUTS).  ``fault``: (faults, noise, stuck, T, t) of :func:`_faulty`
    (no faults: an empty table)."""
    y = _prototype(P, X, (u1, u2), platform, loads, True)
    for i in range(8):
        out[i] = y[i]
    rear, front = y[10], y[11]
    if fault[0].shape[0]:
        rear, front = _faulty(fault[0], fault[1], fault[2], fault[3], fault[4], rear, front)
    _sensor_rates(S, X[8:], rear + noise_rear, front + noise_front, out[8:])
    return y


@_jit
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


@_jit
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


@_jit
def _run(
    P,
    S,
    G,
    E,
    O,
    N,
    M,
    Dv,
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
    """
    T, sign, k_ff, zmp_ref, closed, accel = loop
    n_plant = 8
    nf = S.n
    X = X0.copy()
    k1 = np.empty_like(X)
    k2 = np.empty_like(X)
    k3 = np.empty_like(X)
    Xs = np.empty_like(X)
    u1, u2, p1, p2 = 0.0, 0.0, 0.0, 0.0
    tg, ts, ta = trunk0, 0.0, 0.0
    active = active0
    xr = np.zeros(n_reg)
    z = np.zeros(n_reg + 3)
    noise_rear, noise_front = 0.0, 0.0
    if noise_std > 0.0:
        np.random.seed(seed)
    # Stuck faults: (value, latched) per slot, latched at the fault's first sample.
    stuck = np.zeros(2 * faults.shape[0] + 2)
    rows = 0
    status, stop, cause, signal = _COMPLETED, steps, 0, 0
    h = 0.5 * T
    h6 = T / 6
    for k in range(steps + 1):
        t = k * T
        plat = _platform_motion(profiles, spline, t)
        ld = _foot_loads(loads, t)
        ank = _ankle_reference(ankle, t)
        if excite[0]:
            wt = excite[3] * t
            sw = math.sin(wt)
            tg = excite[2] * sw + excite[1]
            ts = excite[2] * excite[3] * math.cos(wt)
            ta = -excite[2] * excite[3] * excite[3] * sw
        rear_f, front_f = _sensor_filtered(S, X[n_plant:])
        zmp, valid = _sensor_zmp(S, rear_f, front_f, X[n_plant + 2 * nf])
        log_now = k % log_every == 0
        last = k == steps
        if not last:
            # Discrete updates at t, all from the pre-update values (Drake's semantics).
            if noise_std > 0.0:
                noise_rear = noise_std * np.random.standard_normal()
                noise_front = noise_std * np.random.standard_normal()
            terms = _motor_terms(E, ank[0], tg)
            nu1, nu2, np1, np2 = _smc_law(
                G, terms, ank[0], tg, ank[1], ts, ank[2], ta, X[0], X[1], X[4], X[5]
            )
            ng, ns, na, nactive = tg, ts, ta, active
            if closed:
                error = sign * (zmp_ref - zmp)
                ff_term = k_ff * ank[1]
                if n_reg:
                    z[:n_reg] = xr
                    z[n_reg] = error
                    v0, v1 = 0.0, 0.0
                    for j in range(n_reg + 1):
                        v0 += N[0, j] * z[j]
                        v1 += N[1, j] * z[j]
                else:
                    v0, v1 = Dv[0] * error, Dv[1] * error
                ng, ns, nactive, dv0, dv1 = _outer_law(O, tg, ts, active, ff_term, v0, v1)
                if n_reg:
                    z[n_reg + 1] = dv0
                    z[n_reg + 2] = dv1
                    for i in range(n_reg):
                        acc = 0.0
                        for j in range(n_reg + 3):
                            acc += M[i, j] * z[j]
                        xr[i] = acc
                na = (ns - ts) / T if accel else 0.0
            # The first RK3 stage is at (x, t): its cells and true ZMP (which do not depend
            # on u) are the logged and monitored ones.
            y = _derivatives(
                P,
                S,
                X,
                nu1,
                nu2,
                plat,
                ld,
                noise_rear,
                noise_front,
                k1,
                (faults, fault_noise, stuck, T, t),
            )
        else:
            y = _prototype(P, X, (u1, u2), plat, ld, True)
        # The readings after the faults at (x, t), before this instant's latch (the guard's
        # view).  A stuck fault latches the reading at its first sample, which the first
        # stage above has already seen unchanged (the same value).
        fr, ff = y[10], y[11]
        if faults.shape[0]:
            fr, ff = _faulty(faults, fault_noise, stuck, T, t, fr, ff)
            for i in range(faults.shape[0]):
                if faults[i, 1] == _STUCK and faults[i, 2] == t:
                    slot = int(faults[i, 7])
                    stuck[2 * slot] = y[10] if faults[i, 0] == 0.0 else y[11]
                    stuck[2 * slot + 1] = 1.0
        bad = _finite_code(X, n_plant, y, zmp, u1, u2, p1, p2, tg, ts, ta, fr, ff) if guard else 0
        tip = 0
        if tipping[0] and bad == 0:
            tip = _tipping_code(
                y[10], y[11], tipping[3], tipping[4], tipping[5], tipping[6], tipping[1], tipping[2]
            )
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
            status, stop, cause, signal = _NUMERICAL, k, 4, bad
            break
        if tip:
            status, stop, cause = _TIPPED, k, tip
            break
        if last:
            break
        u1, u2, p1, p2 = nu1, nu2, np1, np2
        tg, ts, ta, active = ng, ns, na, nactive
        plat = _platform_motion(profiles, spline, t + h)
        ld = _foot_loads(loads, t + h)
        for i in range(X.shape[0]):
            Xs[i] = X[i] + h * k1[i]
        _derivatives(
            P,
            S,
            Xs,
            u1,
            u2,
            plat,
            ld,
            noise_rear,
            noise_front,
            k2,
            (faults, fault_noise, stuck, T, t + h),
        )
        plat = _platform_motion(profiles, spline, t + T)
        ld = _foot_loads(loads, t + T)
        for i in range(X.shape[0]):
            Xs[i] = X[i] + T * (2 * k2[i] - k1[i])
        _derivatives(
            P,
            S,
            Xs,
            u1,
            u2,
            plat,
            ld,
            noise_rear,
            noise_front,
            k3,
            (faults, fault_noise, stuck, T, t + T),
        )
        for i in range(X.shape[0]):
            X[i] = X[i] + h6 * (k1[i] + 4 * k2[i] + k3[i])
    return rows, status, stop, cause, signal


# ------------------------------------------------------------------ the Python side
#: Log rows of :func:`_run` by signal name (Drake's CascadeLog names).
KERNEL_SIGNALS = {
    "zmp": slice(1, 2),
    "true_zmp": slice(2, 3),
    "state": slice(3, 11),
    "motor_voltage_V": slice(11, 13),
    "sliding_variables": slice(13, 15),
    "trunk_motor_reference": slice(15, 18),
    "active_regulator": slice(18, 19),
    "contact_valid": slice(19, 20),
    "load_cell_forces": slice(20, 22),
    "platform_motion": slice(22, 25),
    "foot_loads": slice(25, 29),
    "ankle_reference": slice(29, 32),
}
_LOG_COLUMNS = 32


@dataclass
class KernelLog:
    """Logged signals of one kernel run: ``signals[name]`` has shape (components, samples)
    on the time grid ``t``, as :class:`~biped_zmp.simulation.cascade.CascadeLog`."""

    t: np.ndarray
    signals: dict
    outcome: RunOutcome = field(default_factory=RunOutcome)

    def __getitem__(self, name):
        return self.signals[name]

    @property
    def zmp(self) -> np.ndarray:
        """The measured (filtered) normalised ZMP."""
        return self.signals["zmp"][0]

    @property
    def true_zmp(self) -> np.ndarray:
        """The plant's true normalised ZMP."""
        return self.signals["true_zmp"][0]

    @property
    def motor_state(self) -> np.ndarray:
        """gamma1, gamma2, gamma1_dot, gamma2_dot [motor rad, motor rad/s]."""
        return self.signals["state"][[0, 1, 4, 5]]

    @property
    def trunk_reference(self) -> np.ndarray:
        """The outer loop's trunk set point (position, speed, acceleration)."""
        return self.signals["trunk_motor_reference"]


def _spline_rows(profile: PlatformProfile) -> list:
    """A PlatformProfile's cubic as rows (segment start, coefficients of 1, dt, dt^2, dt^3),
    then (end time, end tilt, 0, 0, 0): each segment's Taylor coefficients at its start
    (exact for a cubic), from Drake's own PiecewisePolynomial and its derivatives."""
    traj = profile._traj
    d1, d2, d3 = traj.derivative(1), traj.derivative(2), traj.derivative(3)
    rows = []
    for i in range(traj.get_number_of_segments()):
        t0 = float(traj.start_time(i))
        rows.append(
            (
                t0,
                float(traj.value(t0)[0, 0]),
                float(d1.value(t0)[0, 0]),
                float(d2.value(t0)[0, 0]) / 2.0,
                float(d3.value(t0)[0, 0]) / 6.0,
            )
        )
    rows.append((float(profile._t_end), float(profile._y_end), 0.0, 0.0, 0.0))
    return rows


def _profiles_table(profiles) -> tuple:
    """(profile rows, spline rows) of the platform profiles."""
    rows, spline = [], []
    for i, prof in enumerate(profiles):
        if type(prof) is PlatformStep:
            rows.append((_STEP, prof.amplitude_rad, prof.start_time_s, prof.rise_time_s))
        elif type(prof) is PlatformSinusoid:
            rows.append((_SINUSOID, prof.amplitude_rad, prof.start_time_s, prof.frequency_hz))
        elif type(prof) is PlatformProfile:
            segment_rows = _spline_rows(prof)
            rows.append((_PROFILE, len(spline), len(segment_rows) - 1, 0.0))
            spline.extend(segment_rows)
        else:
            fail(
                f"CascadeConfig.platform_profiles[{i}]",
                "a PlatformStep, PlatformSinusoid or PlatformProfile",
                type(prof).__name__,
            )
    return (
        np.array(rows, dtype=float).reshape(-1, 4),
        np.array(spline, dtype=float).reshape(-1, 5),
    )


def _faults_table(faults, sample_period_s: float) -> tuple:
    """(fault rows, noise samples) as LoadCellFaultInjector builds them: windows on the sample
    grid, the noise bursts' samples drawn from ``default_rng(seed)``."""
    T = float(sample_period_s)
    rows, noise = [], []
    n_stuck = 0
    for f in faults:
        k0 = math.ceil(f.start_time_s / T - 1e-9)
        t0 = k0 * T
        t1 = math.inf if f.end_time_s is None else math.ceil(f.end_time_s / T - 1e-9) * T
        base, n, slot = len(noise), 0, -1
        if f.kind == "noise_burst":
            n = int(round((t1 - t0) / T)) + 2
            noise.extend(f.noise_std_N * np.random.default_rng(f.seed).standard_normal(n))
        if f.kind == "stuck":
            slot, n_stuck = n_stuck, n_stuck + 1
        rows.append(
            (
                float(f.cell_index),
                float(LOAD_CELL_FAULT_KINDS.index(f.kind)),
                t0,
                t1,
                float(f.saturation_N),
                float(base),
                float(n),
                float(slot),
            )
        )
    return np.array(rows, dtype=float).reshape(-1, 8), np.array(noise + [0.0], dtype=float)


def _loads_table(loads) -> np.ndarray:
    rows = [
        (
            ld.mass_kg,
            ld.position_m,
            ld.place_time_s,
            ld.remove_time_s,
            ld.placement_s,
            ld.shape_code,
        )
        for ld in loads
        if isinstance(ld, FootLoad)
    ]
    return np.array(rows, dtype=float).reshape(-1, 6)


# The outer loop's construction (regulator discretisation, about 8 ms) for the last few
# controllers: the copies of a campaign share one controller, which never sees the sample.
_CONTROLLERS: list = []
_CONTROLLERS_KEPT = 8


def _controller(config: CascadeConfig, trunk0: float):
    """(controller, N, M, Dv) of ``config``'s outer loop; the initial set point only sets the
    run's initial state and region, not these."""
    # Keyed by the parameters themselves (those a prototype implies when none are given: a
    # campaign's copies differ in their prototype, rarely in these).
    params = (
        config.outer_loop
        if config.outer_loop is not None
        else default_outer_loop_params(config.prototype)
    )
    key = (
        repr(params),
        config.closed_loop,
        config.k_ff,
        regulator_key(config.regulator_centre),
        regulator_key(config.regulator_end),
    )
    for entry in _CONTROLLERS:
        if entry[0] == key:
            return entry[2]
    outer = outer_loop_controller(config, trunk0)
    N, M, Dv = (np.ascontiguousarray(a, dtype=float) for a in outer.regulator_matrices())
    value = (outer, N, M, Dv)
    # The entry holds the regulators, so that an identity key keeps its object's id.
    _CONTROLLERS.insert(0, (key, (config.regulator_centre, config.regulator_end), value))
    del _CONTROLLERS[_CONTROLLERS_KEPT:]
    return value


def regulator_key(regulator):
    """A regulator by its numbers (a campaign builds a new but equal object per run): a
    python-control state-space or transfer function by the bytes of its matrices or
    coefficients and its sample time; anything else by identity."""
    if regulator is None:
        return None
    if isinstance(regulator, control.StateSpace):
        mats = (regulator.A, regulator.B, regulator.C, regulator.D)
        return ("ss", regulator.dt) + tuple((m.shape, np.asarray(m, float).tobytes()) for m in mats)
    if isinstance(regulator, control.TransferFunction):
        coefs = [np.asarray(c, float).tobytes() for c in regulator.num_array.ravel()]
        coefs += [np.asarray(c, float).tobytes() for c in regulator.den_array.ravel()]
        return ("tf", regulator.dt, regulator.num_array.shape) + tuple(coefs)
    return ("object", id(regulator))


def kernel_inputs(config: CascadeConfig) -> dict:
    """The compiled loop's arguments for ``config`` (built as the Drake diagram builds its
    systems), without the duration and the log."""
    if getattr(config, "regulators", None) is not None:
        # The compiled outer loop is the centre/end pair of outer_loop_law.
        fail(
            "CascadeConfig.regulators",
            "None on the kernel (regulator_centre and regulator_end; use the Drake diagram "
            "for a schedule of more regions)",
            f"{len(config.regulators)} regulators",
        )
    if config.fault_response != "none":
        # The fallback gate acts on the plausibility monitor's flags, which the kernel does
        # not compute.
        fail(
            "CascadeConfig.fault_response",
            "'none' on the kernel (use the Drake diagram for 'hold')",
            config.fault_response,
        )
    rest = resting_point(
        config.prototype, config.initial_ankle_motor_rad, config.initial_trunk_motor_rad
    )
    sensors = (
        ForceSensorParams(foot=config.prototype.foot) if config.sensors is None else config.sensors
    )
    estimator = ForceSensorZmpEstimator(sensors, initial_cell_forces_N=tuple(rest.cell_forces_N))
    x_est = estimator.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
    outer, N, M, Dv = _controller(config, rest.trunk_motor_rad)
    params = outer.params
    tipping = config.tipping
    if tipping is True:
        tipping = TippingParams()
    foot = config.prototype.foot
    tip = (
        bool(tipping),
        float(tipping.zmp_limit) if tipping else 1.0,
        float(tipping.min_normal_load_N) if tipping else 0.0,
        float(foot.rear_cell_position_m),
        float(foot.front_cell_position_m),
        float(foot.centre_position_m),
        float(0.5 * foot.length_m),
    )
    g0 = float(rest.trunk_motor_rad)
    loop = (
        float(config.inner_loop.sample_period_s),
        float(params.error_sign),
        float(params.k_ff),
        float(config.zmp_reference),
        bool(params.zmp_loop_enabled),
        params.acceleration_output == "backward_difference",
    )
    if abs(params.sample_period_s - config.inner_loop.sample_period_s) > 1e-15:
        fail(
            "ZmpControllerParams.sample_period_s",
            f"the inner loop's {config.inner_loop.sample_period_s} s on the kernel",
            params.sample_period_s,
        )
    profiles, spline = _profiles_table(config.platform_profiles)
    faults, fault_noise = _faults_table(config.faults, config.inner_loop.sample_period_s)
    return dict(
        P=plant_constants(config.prototype),
        S=sensor_constants(sensors),
        G=sliding_mode_constants(config.inner_loop),
        E=estimated_model_constants(EstimatedMotorModel()),
        O=outer.core_constants(),
        N=N,
        M=M,
        Dv=Dv,
        n_reg=int(M.shape[0]),
        loop=loop,
        profiles=profiles,
        spline=spline,
        loads=_loads_table(config.foot_loads),
        faults=faults,
        fault_noise=fault_noise,
        ankle=(
            float(rest.ankle_motor_rad),
            float(config.ankle_amplitude_rad),
            float(config.ankle_frequency_hz),
            float(config.ankle_start_time_s),
        ),
        X0=np.concatenate([rest.plant_state, x_est]).astype(float),
        trunk0=g0,
        active0=int(outer.initial_region(g0)),
        noise_std=float(config.force_noise_std_N),
        seed=int(config.noise_seed),
        tipping=tip,
        guard=bool(config.numerical_guard),
    )


def _outcome(status, t, cause, signal) -> RunOutcome:
    cause_name = _CAUSES[cause]
    if status == _COMPLETED:
        return RunOutcome("completed", t)
    if status == _TIPPED:
        return RunOutcome(
            "tipped",
            t,
            f"tipped: {cause_name}: the true ZMP or the normal "
            f"load left the support at t = {t:.6f} s",
            cause_name,
            "tipping_monitor",
        )
    label = _SIGNALS[signal]
    return RunOutcome(
        "numerical_failure",
        t,
        f"numerical failure: non-finite value in "
        f"{label}, produced by {label.split('.')[0]}, at t = {t:.6f} s",
        "non_finite",
        label.split(".")[0],
        label,
    )


def run_kernel(
    inputs: dict, duration_s: float, log_period_s: float, *, trunk_excitation=None
) -> KernelLog:
    """Run the compiled loop on :func:`kernel_inputs` for ``duration_s``, logging every
    ``round(log_period_s / T)`` samples (and at a stop).

    ``trunk_excitation``: ``(amplitude [motor rad], frequency [rad/s])`` replaces the trunk
    set point by ``centre + A sin(w t)`` (the initial trunk angle as centre) read at each
    sample, as the identification experiment's sinusoidal source (Caballero et al. 2004,
    sec. 7.1); the outer loop must be off (``closed_loop=False``).
    """
    check_positive("duration_s", duration_s, unit="s")
    check_positive("log_period_s", log_period_s, unit="s")
    a = inputs
    T = a["loop"][0]
    excite = (False, 0.0, 0.0, 1.0)
    if trunk_excitation is not None:
        amplitude, frequency = (float(v) for v in trunk_excitation)
        check_number("trunk_excitation amplitude", amplitude, unit="motor rad")
        check_positive("trunk_excitation frequency", frequency, unit="rad/s")
        if a["loop"][4]:
            fail(
                "trunk_excitation",
                "None with the outer loop on (closed_loop=False for a trunk excitation)",
                trunk_excitation,
            )
        excite = (True, float(a["trunk0"]), amplitude, frequency)
    steps = int(math.floor(duration_s / T + 1e-9))
    log_every = max(1, int(round(log_period_s / T)))
    log = np.empty((_LOG_COLUMNS, steps // log_every + 2))
    rows, status, stop, cause, signal = _run(
        a["P"],
        a["S"],
        a["G"],
        a["E"],
        a["O"],
        a["N"],
        a["M"],
        a["Dv"],
        a["n_reg"],
        a["loop"],
        a["profiles"],
        a["spline"],
        a["loads"],
        a["ankle"],
        excite,
        a["faults"],
        a["fault_noise"],
        a["X0"],
        a["trunk0"],
        a["active0"],
        steps,
        log_every,
        a["noise_std"],
        a["seed"],
        a["tipping"],
        a["guard"],
        log,
    )
    # Views of the log by signal (copies cost more than the run's Python set-up on 10 s).
    signals = {name: log[cols, :rows] for name, cols in KERNEL_SIGNALS.items()}
    return KernelLog(
        t=log[0, :rows], signals=signals, outcome=_outcome(status, stop * T, cause, signal)
    )


def simulate_kernel(
    config: CascadeConfig, duration_s: float, *, seed: int | None = None
) -> KernelLog:
    """Run ``config`` for ``duration_s`` on the compiled loop (:func:`kernel_inputs`, then
    :func:`run_kernel` at ``config.log_period_s``).

    ``seed`` replaces ``config.noise_seed`` for the load-cell noise (numba's generator: the
    same statistics as the Drake diagram's RandomSource, not the same draws).  Load-cell
    faults run as the Drake diagram's injector; a fault response other than ``"none"`` is not
    supported (ValueError: use the Drake diagram).
    """
    if not isinstance(config, CascadeConfig):
        fail("config", "a CascadeConfig", type(config).__name__)
    check_positive("duration_s", duration_s, unit="s")
    inputs = kernel_inputs(config)
    if seed is not None:
        inputs["seed"] = int(seed)
    return run_kernel(inputs, duration_s, config.log_period_s)


def simulate_cascade_kernel(
    config: CascadeConfig, duration_s: float, *, seed: int | None = None
) -> CascadeLog:
    """:func:`simulate_kernel` as a :class:`~biped_zmp.simulation.cascade.CascadeLog`: the
    Drake diagram's signal names and shapes (``zmp``, ``true_zmp``, ``contact_valid``,
    ``state``, ``load_cell_forces``, ``motor_voltage_V``, ``sliding_variables``,
    ``trunk_motor_reference``, ``active_regulator``, ``platform_motion``, ``foot_loads``,
    ``ankle_reference``) every ``config.log_period_s`` (a whole number of 0.9 ms samples),
    and the run's outcome; what experiment metrics read from a run."""
    log = simulate_kernel(config, duration_s, seed=seed)
    return CascadeLog(t=log.t, signals=log.signals, outcome=log.outcome)


def compile_kernel() -> float:
    """Compile (or load from the numba cache) the loop with a 10 ms run; the seconds it
    took.  Called before starting worker processes, so that they load one cache instead of
    each compiling."""
    t0 = time.perf_counter()
    simulate_kernel(_e1_config(), 0.01)
    return time.perf_counter() - t0


def _e1_config(log_period_s: float = 0.0009) -> CascadeConfig:
    return CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 1.0, 5.0)], log_period_s=log_period_s)


def _cold_compile_seconds() -> float:
    """First call of the kernel in a fresh process with an empty numba cache [s]."""
    # A subprocess: the only way to time numba's compile from nothing.
    script = (
        "import time; t0 = time.perf_counter();"
        "from biped_zmp.simulation import kernel as k;"
        "k.simulate_kernel(k._e1_config(), 0.01);"
        "print(time.perf_counter() - t0)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run(
            [sys.executable, "-c", script],
            env=env,
            check=True,
            capture_output=True,
            text=True,
            cwd=Path(__file__).parents[2],
        )
    return float(out.stdout.strip().splitlines()[-1])


def kernel_benchmark(duration_s: float = 20.0, *, cold: bool = True) -> dict:
    """Real-time factor of an E1 run (1 kg at the front from 1 s to 5 s) on one core, warm.

    Returns ``duration_s``; ``setup_s`` (:func:`kernel_inputs`: the resting point and the
    regulators' discretisation, in Python); ``loop_s`` and ``real_time_factor`` (simulated
    time over ``loop_s``, the compiled loop alone); ``total_real_time_factor`` (setup
    included); ``us_per_sample``; ``first_call_s`` (this process's first call: a cache load
    when the numba cache is warm) and, with ``cold``, ``cold_compile_s``
    (:func:`_cold_compile_seconds`).
    """
    check_positive("duration_s", duration_s, unit="s")
    config = _e1_config(log_period_s=0.005)
    t0 = time.perf_counter()
    inputs = kernel_inputs(config)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_kernel(inputs, 0.01, config.log_period_s)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    log = run_kernel(inputs, duration_s, config.log_period_s)
    loop = time.perf_counter() - t0
    samples = duration_s / config.inner_loop.sample_period_s
    result = {
        "duration_s": duration_s,
        "setup_s": setup,
        "loop_s": loop,
        "real_time_factor": duration_s / loop,
        "total_real_time_factor": duration_s / (loop + setup),
        "us_per_sample": 1e6 * loop / samples,
        "first_call_s": first,
        "completed": log.outcome.completed,
    }
    if cold:
        result["cold_compile_s"] = _cold_compile_seconds()
    return result
