"""Closed-loop metrics of the paper's experiments (Caballero et al. 2004, secs. 8-10): pure
functions on sampled signals (numpy arrays) and on
:class:`biped_zmp.simulation.cascade.CascadeLog`; the one definition used by the experiments
(:mod:`biped_zmp.experiments.runs`) and the Monte Carlo campaigns
(:mod:`biped_zmp.experiments.campaign`).

Conventions
-----------
* Signals are sampled on an increasing time grid ``t`` [s] (the cascade's loggers use a
  uniform grid).  A window ``[t_start, t_end]`` selects the samples with
  ``t_start <= t <= t_end`` (None: open end).
* Durations of a condition ("time outside", "time at the limit") are left-rectangle sums: each
  sample k where the condition holds counts ``t[k+1] - t[k]`` (the last sample counts the
  previous spacing).
* The ZMP is normalised to half the foot (+-1 = foot edges).  The paper's "ZMP stability
  margin" (Caballero et al. 2004, sec. 8) is read as the largest deviation of the ZMP from
  its reference: :func:`stability_margin`.
* A settling time is always taken into a band stated by the caller (:func:`settling_time`'s
  ``band``): the experiments use a band per disturbance event (``MetricSpec``), a campaign
  one band for every run (``CampaignSpec.settling_band``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "window_mask",
    "settling_time",
    "running_mean",
    "centred_mean",
    "fraction_at_limits",
    "fraction_at_rail",
    "stability_margin",
    "rms",
    "mean_and_amplitude",
    "peak_excursion",
    "pre_event_level",
    "time_outside_support",
    "time_at_limits",
    "tracking_errors",
    "tracking_error_stats",
    "sliding_band_exits",
    "switching_events",
    "set_point_jumps",
]


def _arrays(t, y):
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if t.shape != y.shape:
        raise ValueError(
            f"y has {y.size} samples, t has {t.size}: allowed range is the same length"
        )
    if t.size and np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    return t, y


def window_mask(t, t_start=None, t_end=None) -> np.ndarray:
    """Boolean mask of the samples with ``t_start <= t <= t_end`` (None: open end)."""
    t = np.asarray(t, dtype=float)
    mask = np.ones(t.shape, dtype=bool)
    if t_start is not None:
        mask &= t >= t_start - 1e-12
    if t_end is not None:
        mask &= t <= t_end + 1e-12
    return mask


def _durations(t: np.ndarray) -> np.ndarray:
    """Left-rectangle weights: dt[k] = t[k+1] - t[k], the last one repeats the previous."""
    if t.size == 0:
        return t.copy()
    if t.size == 1:
        return np.zeros(1)
    dt = np.diff(t)
    return np.append(dt, dt[-1])


def settling_time(t, y, ref=0.0, band=0.02, t_start=0.0, t_end=None, average_s=0.0):
    """Time after ``t_start`` from which ``|y - ref| <= band`` holds up to ``t_end``.

    With ``average_s > 0`` the test is on ``y`` averaged over a centred window of
    ``average_s`` (the relay inner loop's chatter and the ripple it drives average out, so
    the time no longer depends on which chatter peak happens to be the last one outside);
    the window is cut at the event window's ends.  The time is where the (averaged) deviation
    crosses the band for the last time, interpolated linearly between the last sample
    outside and the first inside, so that it moves continuously with the signal: a
    well-conditioned number (``docs/experiments.md``).  Returns 0.0 when the signal never
    leaves the band in the window, and ``None`` when it is still outside at the window's
    last sample (it never settles in the window).

    Parameters
    ----------
    t, y : array_like
        Time grid [s] and signal.
    ref : float
        Reference value.
    band : float
        Half-width of the band, > 0.
    t_start : float
        The disturbance instant [s].
    t_end : float or None
        End of the window (next disturbance, or None for the end of the record).
    average_s : float
        Length of the centred moving average [s] (0: the raw samples).
    """
    if not (isinstance(band, (int, float)) and band > 0 and math.isfinite(band)):
        raise ValueError(f"band = {band!r} is outside the allowed range: a finite number > 0")
    if not (isinstance(average_s, (int, float)) and 0 <= average_s < math.inf):
        raise ValueError(f"average_s = {average_s!r} is outside the allowed range: >= 0")
    t, y = _arrays(t, y)
    m = window_mask(t, t_start, t_end)
    tw, yw = t[m], y[m]
    if tw.size == 0:
        raise ValueError(f"the window [{t_start}, {t_end}] holds no samples")
    if average_s > 0 and tw.size > 2:
        yw = centred_mean(tw, yw, average_s)
    d = np.abs(yw - ref)
    outside = np.nonzero(d > band)[0]
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == tw.size - 1:
        return None
    d0, d1 = d[last], d[last + 1]
    frac = (d0 - band) / (d0 - d1) if d0 > d1 else 1.0
    return float(tw[last] + frac * (tw[last + 1] - tw[last]) - t_start)


def centred_mean(t, y, width_s: float) -> np.ndarray:
    """Mean of ``y`` over a centred window of ``round(width_s / dt) | 1`` samples (``dt`` the
    median spacing), shrunk symmetrically near the ends so that no sample outside ``y``
    is used."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    h = max(0, int(round(width_s / dt)) // 2)
    if h == 0:
        return y.copy()
    n = y.size
    k = np.arange(n)
    half = np.minimum(h, np.minimum(k, n - 1 - k))
    c = np.concatenate([[0.0], np.cumsum(y)])
    return (c[k + half + 1] - c[k - half]) / (2 * half + 1)


def running_mean(t, y, period_s: float) -> np.ndarray:
    """Mean of ``y`` over the last ``period_s`` (trailing window of ``round(period_s / dt)``
    samples, ``dt`` the median spacing of ``t``); NaN until the first full window.  Over one
    period of a sinusoidal disturbance: the level it oscillates about."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    n = max(1, int(round(period_s / dt)))
    c = np.cumsum(np.concatenate([[0.0], y]))
    out = np.full(y.shape, np.nan)
    out[n - 1 :] = (c[n:] - c[:-n]) / n
    return out


def stability_margin(t, y, ref=0.0, t_start=None, t_end=None) -> float:
    """The paper's ZMP stability margin: ``max |y - ref|`` over the window."""
    t, y = _arrays(t, y)
    m = window_mask(t, t_start, t_end)
    if not m.any():
        raise ValueError(f"the window [{t_start}, {t_end}] holds no samples")
    return float(np.max(np.abs(y[m] - ref)))


def rms(t, y, ref=0.0, t_start=None, t_end=None) -> float:
    """Root-mean-square of ``y - ref`` over the window's samples (uniform grid assumed)."""
    t, y = _arrays(t, y)
    m = window_mask(t, t_start, t_end)
    if not m.any():
        raise ValueError(f"the window [{t_start}, {t_end}] holds no samples")
    return float(np.sqrt(np.mean((y[m] - ref) ** 2)))


def mean_and_amplitude(t, y, t_start=None, t_end=None):
    """Sample mean and half peak-to-peak of ``y`` over the window (for a sinusoid over whole
    periods: its offset and amplitude)."""
    t, y = _arrays(t, y)
    m = window_mask(t, t_start, t_end)
    if not m.any():
        raise ValueError(f"the window [{t_start}, {t_end}] holds no samples")
    return float(np.mean(y[m])), float(0.5 * (np.max(y[m]) - np.min(y[m])))


def pre_event_level(t, y, t_event, pre_window_s=0.2) -> float:
    """Mean of ``y`` over ``[t_event - pre_window_s, t_event)`` (the level a disturbance
    event starts from); the first sample's value if the window holds none."""
    t, y = _arrays(t, y)
    m = (t >= t_event - pre_window_s - 1e-12) & (t < t_event - 1e-12)
    if not m.any():
        return float(y[0])
    return float(np.mean(y[m]))


def peak_excursion(t, y, t_event, t_end=None, pre_window_s=0.2) -> float:
    """Largest ``|y - level|`` in ``[t_event, t_end]`` with ``level`` the pre-event level
    (:func:`pre_event_level`): the size of the transient a disturbance event causes,
    comparable between the open and the closed loop (the open loop's pre-event level after a
    load was placed is the shifted ZMP, the closed loop's is the reference)."""
    level = pre_event_level(t, y, t_event, pre_window_s)
    t, y = _arrays(t, y)
    m = window_mask(t, t_event, t_end)
    if not m.any():
        raise ValueError(f"the window [{t_event}, {t_end}] holds no samples")
    return float(np.max(np.abs(y[m] - level)))


def time_outside_support(t, zmp, limit=1.0, t_start=None, t_end=None) -> float:
    """Time [s] with ``|zmp| >= limit`` (normalised ZMP: +-1 are the foot edges, where the
    support polygon ends), left-rectangle sum over the window."""
    t, z = _arrays(t, zmp)
    m = window_mask(t, t_start, t_end)
    tw, zw = t[m], z[m]
    return float(np.sum(_durations(tw)[np.abs(zw) >= limit]))


def time_at_limits(t, y, lo, hi, tol=1.0, t_start=None, t_end=None) -> float:
    """Time [s] with ``y`` within ``tol`` of ``lo`` or ``hi`` (e.g. the trunk set point held
    at its travel limit by the anti-windup)."""
    t, y = _arrays(t, y)
    m = window_mask(t, t_start, t_end)
    tw, yw = t[m], y[m]
    at = (yw <= lo + tol) | (yw >= hi - tol)
    return float(np.sum(_durations(tw)[at]))


def fraction_at_limits(t, y, lo, hi, tol=1.0, t_start=None, t_end=None) -> float:
    """Fraction of the window's time with ``y`` within ``tol`` of ``lo`` or ``hi``."""
    t, _ = _arrays(t, y)
    m = window_mask(t, t_start, t_end)
    total = float(np.sum(_durations(t[m])))
    return time_at_limits(t, y, lo, hi, tol, t_start, t_end) / total if total > 0 else 0.0


def fraction_at_rail(t, u, limit, rel_tol=0.999, t_start=None, t_end=None) -> float:
    """Fraction of the window's samples with ``|u| >= rel_tol * limit`` (an amplifier at its
    voltage rail, a set point at its speed limit)."""
    t, u = _arrays(t, u)
    m = window_mask(t, t_start, t_end)
    if not m.any() or not math.isfinite(limit):
        return 0.0
    return float(np.mean(np.abs(u[m]) >= rel_tol * limit))


def tracking_errors(log) -> dict:
    """Joint (motor) tracking errors of a cascade run.

    ``e_i = gamma_i - gamma_ri`` [motor rad] and ``e_dot_i`` [motor rad/s] from the plant's
    motor state (``state`` rows 0, 1, 4, 5) and the references the inner loop received
    (``ankle_reference`` and ``trunk_motor_reference`` rows 0, 1).  Returns ``{"t", "e", "e_dot"}``
    with 2 x N arrays (row 0 ankle, row 1 trunk).
    """
    x = np.asarray(log["state"])
    a = np.asarray(log["ankle_reference"])
    r = np.asarray(log["trunk_motor_reference"])
    e = np.vstack([x[0] - a[0], x[1] - r[0]])
    e_dot = np.vstack([x[4] - a[1], x[5] - r[1]])
    return {"t": np.asarray(log.t), "e": e, "e_dot": e_dot}


def tracking_error_stats(log, t_start=None, t_end=None) -> dict:
    """RMS and max |e| [motor rad] per joint over the window: ``{"ankle": {...}, "trunk":
    {...}}``."""
    te = tracking_errors(log)
    m = window_mask(te["t"], t_start, t_end)
    out = {}
    for i, joint in enumerate(("ankle", "trunk")):
        e = te["e"][i][m]
        out[joint] = {
            "rms_motor_rad": float(np.sqrt(np.mean(e**2))),
            "max_abs_motor_rad": float(np.max(np.abs(e))),
        }
    return out


def _runs(flags: np.ndarray):
    """(start, stop) index pairs of the runs of True in a boolean array (stop exclusive)."""
    f = np.concatenate(([False], flags, [False])).astype(np.int8)
    d = np.diff(f)
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


def sliding_band_exits(t, phi, s_a, t_start=None, t_end=None) -> list:
    """Exits of the sliding variables from the quasi-sliding band ``|phi_i| <= s_a,i``.

    Parameters
    ----------
    t : (N,) array
    phi : (n, N) array
        Sliding variables [motor rad/s] (one row per joint).
    s_a : sequence of n floats
        Band half-widths (the printed boundary layer, 20 rad/s).

    Returns
    -------
    list of dict per joint: ``fraction_outside`` (of the window's samples), ``exits`` (number
    of runs of consecutive samples outside), ``longest_exit_s`` (duration of the longest run,
    left-rectangle) and ``max_abs_phi``.
    """
    t = np.asarray(t, dtype=float).ravel()
    phi = np.atleast_2d(np.asarray(phi, dtype=float))
    if phi.shape[1] != t.size or len(s_a) != phi.shape[0]:
        raise ValueError(
            f"phi has shape {phi.shape}, t {t.size} samples, s_a {len(s_a)} "
            "values: allowed is phi (len(s_a), len(t))"
        )
    m = window_mask(t, t_start, t_end)
    tw = t[m]
    dt = _durations(tw)
    out = []
    for row, band in zip(phi, s_a):
        p = row[m]
        outside = np.abs(p) > band
        runs = _runs(outside)
        longest = max((float(np.sum(dt[a:b])) for a, b in runs), default=0.0)
        out.append(
            {
                "fraction_outside": float(np.mean(outside)) if p.size else 0.0,
                "exits": len(runs),
                "longest_exit_s": longest,
                "max_abs_phi": float(np.max(np.abs(p))) if p.size else 0.0,
            }
        )
    return out


def switching_events(t, active) -> list:
    """Changes of the active regulator: ``[{"time_s", "index", "from", "to"}]`` where
    ``index`` is the first sample with the new value."""
    t = np.asarray(t, dtype=float).ravel()
    a = np.rint(np.asarray(active, dtype=float).ravel()).astype(int)
    idx = np.nonzero(np.diff(a))[0] + 1
    return [
        {"time_s": float(t[k]), "index": int(k), "from": int(a[k - 1]), "to": int(a[k])}
        for k in idx
    ]


def set_point_jumps(t, y, event_indices, window_s=0.1) -> list:
    """Size of the change of ``y`` across each event compared with its changes nearby.

    For an event at sample k (the first sample after the event), ``step = max(|y[k] -
    y[k-1]|, |y[k+1] - y[k]|)`` and ``typical`` is the largest ``|y[j+1] - y[j]|`` over the
    other increments within ``window_s`` of ``t[k]``.  ``ratio = step / typical``: about 1 or
    below for a signal that changes smoothly through the event (bumpless transfer), large for
    a jump.  ``typical`` 0 gives ``ratio`` inf if ``step`` > 0, else 1.
    """
    t, y = _arrays(t, y)
    dy = np.abs(np.diff(y))  # dy[j] = |y[j+1] - y[j]|
    out = []
    for k in event_indices:
        k = int(k)
        if not 1 <= k < t.size:
            raise ValueError(f"event index {k} is outside the allowed range: [1, {t.size - 1}]")
        own = [j for j in (k - 1, k) if j < dy.size]
        step = float(max(dy[j] for j in own))
        near = np.nonzero(np.abs(t[:-1] - t[k]) <= window_s)[0]
        others = [j for j in near if j not in own]
        typical = float(max((dy[j] for j in others), default=0.0))
        if typical > 0:
            ratio = step / typical
        else:
            ratio = math.inf if step > 0 else 1.0
        out.append({"time_s": float(t[k]), "step": step, "typical": typical, "ratio": ratio})
    return out
