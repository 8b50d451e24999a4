"""The compiled loop's sources and load-cell faults: the platform tilt, the foot loads, the
ankle reference and the fault injector as compiled functions of tables of numbers, and the
tables built from a configuration's Drake-side objects (as the Drake diagram's systems read
them)."""

from __future__ import annotations

import math

import numpy as np

from biped_zmp.model import disturbances
from biped_zmp.model.disturbances import (
    FootLoad,
    PlatformProfile,
    PlatformSinusoid,
    PlatformStep,
)
from biped_zmp.model.sensor_faults import LOAD_CELL_FAULT_KINDS
from biped_zmp.simulation.kernel_compile import kernel_jit as _jit
from biped_zmp.simulation.kernel_compile import kernel_jit_inline as _inline
from biped_zmp.util.scalar import rebind
from biped_zmp.util.validation import fail

__all__ = [
    "STEP",
    "SINUSOID",
    "PROFILE",
    "DROPOUT",
    "STUCK",
    "SATURATE",
    "BURST",
    "NON_FINITE",
    "platform_motion",
    "foot_loads",
    "ankle_reference",
    "faulty_readings",
    "profiles_table",
    "faults_table",
    "loads_table",
]

# Platform profile kinds (rows of the profile table).
STEP, SINUSOID, PROFILE = 0, 1, 2
# Load-cell fault kinds (biped_zmp.model.sensor_faults.LOAD_CELL_FAULT_KINDS, in its order).
DROPOUT, STUCK, SATURATE, BURST, NON_FINITE = range(5)


# ------------------------------------------------------------------ compiled
# The sources' arithmetic is the model's own functions, compiled.
_sinusoid_with_fade_in = _jit(disturbances.sinusoid_with_fade_in)
_platform_step = _jit(disturbances.platform_step_value)
# foot_load_fraction calls the module's _rise: both copied with _rise bound to its compiled
# copy (numba calls compiled functions only), inlined: the loop evaluates the loads at every
# RK3 stage, three calls per sample otherwise.
_foot_load_fraction = rebind(
    [disturbances._rise, disturbances.foot_load_fraction], {}, wrap=_inline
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


@_inline
def platform_motion(profiles, spline, t):
    """PlatformMotionSource: the sum of the profiles (rows: kind, amplitude, start, rise time
    or frequency; for a PlatformProfile: kind, first row in ``spline``, segments), in their
    order."""
    p0, p1, p2 = 0.0, 0.0, 0.0
    for i in range(profiles.shape[0]):
        if profiles[i, 0] == STEP:
            v = _platform_step(t, profiles[i, 1], profiles[i, 2], profiles[i, 3])
        elif profiles[i, 0] == SINUSOID:
            v = _sinusoid_with_fade_in(t, profiles[i, 1], profiles[i, 3], profiles[i, 2])
        else:
            v = _spline(spline, int(profiles[i, 1]), int(profiles[i, 2]), t)
        p0 += v[0]
        p1 += v[1]
        p2 += v[2]
    return p0, p1, p2


@_inline
def foot_loads(loads, t):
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


@_inline
def ankle_reference(ankle, t):
    """AnkleReferenceSource: centre plus the faded-in sinusoid (centre, amplitude,
    frequency, start).  A zero amplitude gives the centre at rest without the sinusoid's
    trig, which the source otherwise evaluates at every sample from its start on (the same
    values: zero times the sinusoid)."""
    if ankle[1] == 0.0:
        return ankle[0], 0.0, 0.0
    y = _sinusoid_with_fade_in(t, ankle[1], ankle[2], ankle[3])
    return ankle[0] + y[0], y[1], y[2]


@_inline
def faulty_readings(faults, fault_noise, stuck, T, t, rear, front):
    """LoadCellFaultInjector: the readings (rear, front) at ``t`` with every active fault
    applied in list order (rows: cell, kind, start, end, rail, noise offset, noise samples,
    stuck slot; starts and ends on the sample grid)."""
    for i in range(faults.shape[0]):
        t0, t1 = faults[i, 2], faults[i, 3]
        if not (t0 <= t < t1):
            continue
        kind = faults[i, 1]
        y = rear if faults[i, 0] == 0.0 else front
        if kind == DROPOUT:
            y = 0.0
        elif kind == STUCK:
            slot = int(faults[i, 7])
            if stuck[2 * slot + 1] > 0.5:
                y = stuck[2 * slot]
        elif kind == SATURATE:
            y = min(max(y, -faults[i, 4]), faults[i, 4])
        elif kind == BURST:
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


# ------------------------------------------------------------------ tables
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


def profiles_table(profiles) -> tuple:
    """(profile rows, spline rows) of the platform profiles."""
    rows, spline = [], []
    for i, prof in enumerate(profiles):
        if type(prof) is PlatformStep:
            rows.append((STEP, prof.amplitude_rad, prof.start_time_s, prof.rise_time_s))
        elif type(prof) is PlatformSinusoid:
            rows.append((SINUSOID, prof.amplitude_rad, prof.start_time_s, prof.frequency_hz))
        elif type(prof) is PlatformProfile:
            segment_rows = _spline_rows(prof)
            rows.append((PROFILE, len(spline), len(segment_rows) - 1, 0.0))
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


def faults_table(faults, sample_period_s: float) -> tuple:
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


def loads_table(loads) -> np.ndarray:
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
