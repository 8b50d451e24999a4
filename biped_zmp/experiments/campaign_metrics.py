"""A campaign run's metrics (``docs/faults_and_campaigns.md``): :func:`run_metrics` on the
functions of :mod:`biped_zmp.experiments.metrics`, and :func:`log_metrics`, the same numbers
compiled over a kernel log (the same operations in the same order, numpy's pairwise
summation included, so the same bits: ``tests/test_campaign_batch.py``), handing back to
:func:`run_metrics` the cases it does not take (an empty window, where the Python raises)."""

from __future__ import annotations

import math

import numba
import numpy as np

from biped_zmp.experiments import metrics as M
from biped_zmp.experiments.campaign_sampling import CampaignSpec
from biped_zmp.experiments.run_metrics import SETTLING_AVERAGE_S

__all__ = ["run_metrics", "log_metrics", "compile_metrics"]

_jit = numba.njit(cache=True, error_model="numpy")

# The compiled result's codes; its NaN stands for None.
OK, SHORT, NON_FINITE, FALLBACK = 0, 1, 2, 3
_N_OUT = 7
_EPS = 1e-12  # metrics.window_mask's slack [s]


# ------------------------------------------------------------------------------------------
# The Python reference.
# ------------------------------------------------------------------------------------------
def run_metrics(
    spec: CampaignSpec, info: dict, t, zmp, true_zmp, trunk_pos, ref: float, trunk_limits, outcome
) -> dict:
    """Metrics of one run on the samples up to ``outcome.time_s``
    (``docs/faults_and_campaigns.md``); settling times into ``spec.settling_band``, which the
    record states."""
    t = np.asarray(t, float)
    keep = t <= outcome.time_s + 1e-12 if not outcome.completed else np.ones(t.size, bool)
    t, zmp, true_zmp, trunk_pos = t[keep], zmp[keep], true_zmp[keep], trunk_pos[keep]
    out = _empty_record(spec, outcome)
    if t.size < 2:
        return out
    finite = bool(
        np.all(np.isfinite(zmp))
        and np.all(np.isfinite(true_zmp))
        and np.all(np.isfinite(trunk_pos))
    )
    if not finite:
        out["numerical_failure"] = True
        return out
    a0 = info["analysis_start"]
    a1 = info["analysis_end"]
    if (a1 is not None and a1 <= t[0]) or a0 > t[-1]:
        a0, a1 = None, None
    out["margin"] = M.stability_margin(t, zmp, ref, a0, a1)
    out["true_margin"] = M.stability_margin(t, true_zmp, ref, a0, a1)
    out["final_abs_error"] = float(abs(zmp[-1] - ref))
    t_ev, t_next = info["t_event"], info["t_next"]
    if info["period_s"] is not None:
        y = M.running_mean(t, zmp, info["period_s"])
        start = t_ev + info["period_s"]
        m = np.isfinite(y)
        if np.any(m & (t >= start)):
            out["settling_time_s"] = _shift(
                M.settling_time(t[m], y[m], ref, spec.settling_band, start, t_next), start - t_ev
            )
    elif t[-1] > t_ev:
        # The experiments' definition: on the ZMP averaged over the chatter (run_metrics).
        out["settling_time_s"] = M.settling_time(
            t, zmp, ref, spec.settling_band, t_ev, t_next, SETTLING_AVERAGE_S
        )
    w = spec.stability_window_s
    lo, hi = trunk_limits
    last = t >= t[-1] - w
    prev = (t >= t[-1] - 2 * w) & ~last
    peak_last = float(np.max(np.abs(zmp[last] - ref)))
    peak_prev = float(np.max(np.abs(zmp[prev] - ref))) if prev.any() else peak_last
    pinned = M.time_at_limits(t[last], trunk_pos[last], lo, hi, tol=1.0)
    out["trunk_at_limit_s"] = pinned
    out["stable"] = _stable(spec, outcome, peak_last, peak_prev, pinned)
    return out


def _stable(spec, outcome, peak_last: float, peak_prev: float, pinned_s: float) -> bool:
    """A completed run whose ZMP error in the last window is below the bound, not growing
    on the window before, with the trunk at a limit at most half of it."""
    return bool(
        outcome.completed
        and peak_last < spec.stability_bound
        and peak_last <= 1.5 * peak_prev + 0.01
        and pinned_s <= 0.5 * spec.stability_window_s
    )


def _shift(value, offset):
    return None if value is None else float(value + offset)


# ------------------------------------------------------------------------------------------
# Compiled.
# ------------------------------------------------------------------------------------------
@_jit
def _kth_smallest(x, k):
    """The ``k``-th smallest of ``x`` (from 0), ``x`` reordered: Hoare's selection
    (C. A. R. Hoare, Algorithm 65 "Find", CACM 4(7), 1961), whose partition keeps runs of
    equal values balanced (a log's spacings are equal but for roundoff).  A selection, so the
    element ``np.median`` picks, bit for bit; numba's ``np.median`` and ``np.diff`` take
    two thirds of this module's compile."""
    lo, hi = 0, x.size - 1
    while lo < hi:
        pivot = x[(lo + hi) >> 1]
        i, j = lo, hi
        while i <= j:
            while x[i] < pivot:
                i += 1
            while x[j] > pivot:
                j -= 1
            if i <= j:
                x[i], x[j] = x[j], x[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:  # between the two parts: equal to the pivot
            break
    return x[k]


@_jit
def _median_spacing(t, lo, hi):
    """``np.median(np.diff(t[lo:hi]))`` (numba's: the mean of the two middle values of an
    even count as ``(a + b) / 2``); 1 for fewer than two samples."""
    n = hi - lo - 1
    if n < 1:
        return 1.0
    d = np.empty(n)
    for k in range(n):
        d[k] = t[lo + k + 1] - t[lo + k]
    half = n >> 1
    if n & 1:
        return _kth_smallest(d, half)
    a = _kth_smallest(d, half - 1)
    # The selection leaves the larger values after it: the next order statistic is their least.
    b = d[half]
    for k in range(half + 1, n):
        b = min(b, d[k])
    return (a + b) / 2


@_jit
def _settling(tw, yw, ref, band, t_start):
    """metrics.settling_time's tail on the window's samples: NaN for None."""
    n = tw.size
    last = -1
    for k in range(n):
        if abs(yw[k] - ref) > band:
            last = k
    if last < 0:
        return 0.0
    if last == n - 1:
        return np.nan
    d0, d1 = abs(yw[last] - ref), abs(yw[last + 1] - ref)
    frac = (d0 - band) / (d0 - d1) if d0 > d1 else 1.0
    return tw[last] + frac * (tw[last + 1] - tw[last]) - t_start


@_jit
def _window(t, t_start, has_end, t_end):
    lo = 0
    while lo < t.size and not (t[lo] >= t_start - _EPS):
        lo += 1
    hi = lo
    while hi < t.size and (not has_end or t[hi] <= t_end + _EPS):
        hi += 1
    return lo, hi


@_jit
def _centred_mean(tw, yw, width_s):
    dt = _median_spacing(tw, 0, tw.size)
    h = max(0, int(np.rint(width_s / dt)) // 2)
    if h == 0:
        return yw.copy()
    n = yw.size
    c = np.empty(n + 1)
    c[0] = 0.0
    s = 0.0
    for k in range(n):
        s = yw[k] if k == 0 else s + yw[k]
        c[k + 1] = s
    out = np.empty(n)
    for k in range(n):
        half = min(h, min(k, n - 1 - k))
        out[k] = (c[k + half + 1] - c[k - half]) / (2 * half + 1)
    return out


@_jit
def compiled_run_metrics(
    t, zmp, true_zmp, trunk, completed, stop_time, ref, a0, has_a1, a1, t_ev, has_next,
    t_next, period, band, average_s, window, bound, lo_limit, hi_limit,
):  # fmt: skip
    """The run's metrics: ``[code, margin, true_margin, final_abs_error, settling_time_s,
    peak_last, peak_prev]`` (NaN: None; ``period`` NaN: no sinusoid) and the durations of the
    last window's samples at a trunk limit, for numpy to sum (its pairwise summation; numba's
    ``sum`` adds in order).  ``code``: OK, SHORT (fewer than two samples), NON_FINITE,
    FALLBACK (let the Python compute it)."""
    out = np.empty(_N_OUT)
    for k in range(_N_OUT):
        out[k] = np.nan
    none = np.empty(0)
    n = t.size
    if not completed:
        n = 0
        while n < t.size and t[n] <= stop_time + _EPS:
            n += 1
    if n < 2:
        out[0] = SHORT
        return out, none
    for k in range(n):
        if not (np.isfinite(zmp[k]) and np.isfinite(true_zmp[k]) and np.isfinite(trunk[k])):
            out[0] = NON_FINITE
            return out, none
    t = t[:n]
    zmp = zmp[:n]
    # The analysis window.
    use_window = True
    if (has_a1 and a1 <= t[0]) or a0 > t[-1]:
        use_window = False
    lo, hi = _window(t, a0, has_a1, a1) if use_window else (0, n)
    if hi <= lo:
        out[0] = FALLBACK
        return out, none
    margin, true_margin = 0.0, 0.0
    for k in range(lo, hi):
        margin = max(margin, abs(zmp[k] - ref))
        true_margin = max(true_margin, abs(true_zmp[k] - ref))
    out[1], out[2] = margin, true_margin
    out[3] = abs(zmp[n - 1] - ref)
    if np.isfinite(period):
        dt = _median_spacing(t, 0, n)
        m = max(1, int(np.rint(period / dt)))
        start = t_ev + period
        if m <= n:
            # metrics.running_mean: finite from sample m - 1 on.
            c = np.empty(n + 1)
            c[0] = 0.0
            for k in range(n):
                c[k + 1] = c[k] + zmp[k]
            y = np.empty(n - m + 1)
            for k in range(m - 1, n):
                y[k - m + 1] = (c[k + 1] - c[k + 1 - m]) / m
            tm = t[m - 1 :]
            if tm[-1] >= start:
                w0, w1 = _window(tm, start, has_next, t_next)
                if w1 <= w0:
                    out[0] = FALLBACK
                    return out, none
                s = _settling(tm[w0:w1], y[w0:w1], ref, band, start)
                out[4] = s + (start - t_ev)
    elif t[-1] > t_ev:
        w0, w1 = _window(t, t_ev, has_next, t_next)
        if w1 <= w0:
            out[0] = FALLBACK
            return out, none
        tw, yw = t[w0:w1], zmp[w0:w1]
        if average_s > 0 and tw.size > 2:
            yw = _centred_mean(tw, yw, average_s)
        out[4] = _settling(tw, yw, ref, band, t_ev)
    # Stability over the last window.
    t_last = t[-1] - window
    i_last = 0
    while not (t[i_last] >= t_last):
        i_last += 1
    i_prev = 0
    while i_prev < i_last and not (t[i_prev] >= t[-1] - 2 * window):
        i_prev += 1
    peak_last = 0.0
    for k in range(i_last, n):
        peak_last = max(peak_last, abs(zmp[k] - ref))
    peak_prev = peak_last
    if i_prev < i_last:
        peak_prev = 0.0
        for k in range(i_prev, i_last):
            peak_prev = max(peak_prev, abs(zmp[k] - ref))
    out[5], out[6] = peak_last, peak_prev
    # metrics.time_at_limits on the last window: the left-rectangle durations of the samples
    # where the set point is within 1 motor rad of a limit.
    size = n - i_last
    picked = np.empty(size)
    count = 0
    for k in range(i_last, n):
        if size == 1:
            dur = 0.0
        elif k < n - 1:
            dur = t[k + 1] - t[k]
        else:
            dur = t[n - 1] - t[n - 2]
        if trunk[k] <= lo_limit + 1.0 or trunk[k] >= hi_limit - 1.0:
            picked[count] = dur
            count += 1
    out[0] = OK
    return out, picked[:count]


def _empty_record(spec, outcome) -> dict:
    return {
        "fell": outcome.tipped,
        "numerical_failure": outcome.status == "numerical_failure",
        "stable": False,
        "settling_time_s": None,
        "margin": None,
        "true_margin": None,
        "final_abs_error": None,
        "trunk_at_limit_s": None,
        "settling_band": spec.settling_band,
    }


def log_metrics(spec, info, t, zmp, true_zmp, trunk_pos, ref, trunk_limits, outcome) -> dict:
    """:func:`run_metrics` of contiguous float64 signals, compiled."""
    period = info["period_s"]
    a1, t_next = info["analysis_end"], info["t_next"]
    lo, hi = trunk_limits
    r, picked = compiled_run_metrics(
        t, zmp, true_zmp, trunk_pos, bool(outcome.completed), float(outcome.time_s),
        float(ref), float(info["analysis_start"]), a1 is not None,
        0.0 if a1 is None else float(a1), float(info["t_event"]), t_next is not None,
        0.0 if t_next is None else float(t_next), np.nan if period is None else float(period),
        float(spec.settling_band), float(SETTLING_AVERAGE_S), float(spec.stability_window_s),
        float(spec.stability_bound), float(lo), float(hi),
    )  # fmt: skip
    code = int(r[0])
    if code == FALLBACK:
        return run_metrics(spec, info, t, zmp, true_zmp, trunk_pos, ref, trunk_limits, outcome)
    out = _empty_record(spec, outcome)
    if code == NON_FINITE:
        out["numerical_failure"] = True
    if code != OK:
        return out
    margin, true_margin, final, settling, peak_last, peak_prev = (float(v) for v in r[1:])
    pinned = float(np.sum(picked))
    out["margin"] = margin
    out["true_margin"] = true_margin
    out["final_abs_error"] = final
    out["settling_time_s"] = None if math.isnan(settling) else settling
    out["trunk_at_limit_s"] = pinned
    out["stable"] = _stable(spec, outcome, peak_last, peak_prev, pinned)
    return out


def compile_metrics() -> None:
    """Compile (or load from numba's cache) :func:`log_metrics`'s loop: called before worker
    processes start, so that they load one cache instead of each compiling."""
    t = np.linspace(0.0, 0.1, 5)
    compiled_run_metrics(
        t, t, t, t, True, 0.1, 0.0, 0.0, False, 0.0, 0.0, False, 0.0, np.nan, 0.02, 0.0,
        0.05, 0.3, -1.0, 1.0,
    )  # fmt: skip
