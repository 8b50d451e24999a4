"""biped_zmp.experiments.metrics on synthetic signals with closed-form answers."""

import math

import numpy as np
import pytest

from biped_zmp.experiments import metrics as M

DT = 1e-3


def _grid(t_end, dt=DT):
    return np.arange(0.0, t_end + 0.5 * dt, dt)


def test_settling_time_of_an_exponential_is_tau_ln_of_step_over_band():
    # y = d exp(-(t - 1)/tau) after a step at t = 1: inside the band b from
    # t = 1 + tau ln(d / b).
    t = _grid(6.0)
    d, tau, band = 0.03, 0.5, 0.003
    y = np.where(t >= 1.0, d * np.exp(-(t - 1.0) / tau), 0.0)
    expected = tau * math.log(d / band)  # 1.1513 s
    ts = M.settling_time(t, y, 0.0, band, t_start=1.0)
    assert ts == pytest.approx(expected, abs=1.5 * DT)


def test_settling_time_zero_when_never_outside_and_none_when_never_settles():
    t = _grid(3.0)
    assert M.settling_time(t, 0.001 * np.sin(t), 0.0, 0.002, 0.5) == 0.0
    # A ramp away from the reference never settles.
    assert M.settling_time(t, 0.01 * t, 0.0, 0.002, 0.5) is None
    # A window that ends before the decay has finished: None; a longer window: settles.
    y = np.where(t >= 1.0, 0.03 * np.exp(-(t - 1.0) / 0.5), 0.0)
    assert M.settling_time(t, y, 0.0, 0.003, 1.0, t_end=1.5) is None
    assert M.settling_time(t, y, 0.0, 0.003, 1.0, t_end=3.0) is not None


def test_settling_time_respects_the_reference_and_rejects_bad_band():
    t = _grid(4.0)
    ref = -0.0247
    y = ref + np.where(t >= 1.0, 0.02 * np.exp(-(t - 1.0)), 0.0)
    assert M.settling_time(t, y, ref, 0.002, 1.0) == pytest.approx(math.log(10.0), abs=2 * DT)
    with pytest.raises(ValueError, match="band"):
        M.settling_time(t, y, ref, 0.0, 1.0)


def test_stability_margin_rms_mean_amplitude_of_a_sinusoid():
    # Whole periods of c + A sin(2 pi f t): margin |c| + A about ref 0, RMS sqrt(c^2 + A^2/2),
    # mean c, amplitude A.
    f, A, c = 0.5, 0.12, 0.03
    t = _grid(10.0)
    y = c + A * np.sin(2 * np.pi * f * t)
    assert M.stability_margin(t, y, 0.0, 2.0, 6.0) == pytest.approx(abs(c) + A, rel=1e-6)
    assert M.rms(t, y, 0.0, 2.0, 6.0 - DT) == pytest.approx(math.sqrt(c**2 + A**2 / 2), rel=1e-4)
    mean, amp = M.mean_and_amplitude(t, y, 2.0, 6.0 - DT)
    assert mean == pytest.approx(c, abs=1e-5)
    assert amp == pytest.approx(A, rel=1e-6)
    # About a non-zero reference.
    assert M.stability_margin(t, y, c, 2.0, 6.0) == pytest.approx(A, rel=1e-6)


def test_peak_excursion_is_measured_from_the_pre_event_level():
    t = _grid(4.0)
    level = 0.029
    y = np.where(t < 2.0, level, level - 0.057 * (1 - np.exp(-(t - 2.0) / 0.1)))
    assert M.pre_event_level(t, y, 2.0, 0.2) == pytest.approx(level)
    assert M.peak_excursion(t, y, 2.0, None, 0.2) == pytest.approx(0.057, rel=1e-3)


def test_time_outside_support_of_a_sinusoid_matches_the_arcsine_law():
    # |A sin| >= L for a fraction 1 - (2/pi) asin(L/A) of each period.
    A, L, f = 1.3, 1.0, 1.0
    t = _grid(4.0, 1e-4)
    y = A * np.sin(2 * np.pi * f * t)
    expected = 4.0 * (1 - 2 / np.pi * math.asin(L / A))
    assert M.time_outside_support(t, y, L) == pytest.approx(expected, abs=2e-3)
    assert M.time_outside_support(t, 0.5 * y / A, L) == 0.0


def test_time_at_limits():
    t = _grid(3.0)
    y = np.clip(600.0 * t, None, 568.8)  # reaches the limit at 0.948 s
    assert M.time_at_limits(t, y, -93.3, 568.8, tol=1.0) == pytest.approx(
        3.0 - (568.8 - 1.0) / 600.0, abs=2 * DT
    )


def test_sliding_band_exits_counts_runs_and_durations():
    t = _grid(2.0)
    phi = np.zeros((2, t.size))
    # Joint 0: two excursions above s_a = 20, of 0.05 s and 0.1 s.
    phi[0, (t >= 0.5) & (t < 0.55)] = 25.0
    phi[0, (t >= 1.2) & (t < 1.3)] = -30.0
    phi[1] = 10.0  # joint 1 always inside
    out = M.sliding_band_exits(t, phi, (20.0, 20.0))
    assert out[0]["exits"] == 2
    assert out[0]["longest_exit_s"] == pytest.approx(0.1, abs=1.5 * DT)
    assert out[0]["fraction_outside"] == pytest.approx(0.15 / 2.0, abs=2e-3)
    assert out[0]["max_abs_phi"] == 30.0
    assert out[1] == {
        "fraction_outside": 0.0,
        "exits": 0,
        "longest_exit_s": 0.0,
        "max_abs_phi": 10.0,
    }
    # A window that starts after the first excursion sees one.
    assert M.sliding_band_exits(t, phi, (20.0, 20.0), t_start=1.0)[0]["exits"] == 1
    with pytest.raises(ValueError):
        M.sliding_band_exits(t, phi, (20.0,))


def test_switching_events_and_set_point_jumps():
    t = _grid(2.0, 0.005)
    active = np.where((t >= 0.5) & (t < 1.5), 1.0, 0.0)
    ev = M.switching_events(t, active)
    assert [(e["from"], e["to"]) for e in ev] == [(0, 1), (1, 0)]
    assert [e["time_s"] for e in ev] == pytest.approx([0.5, 1.5])
    idx = [e["index"] for e in ev]
    smooth = 270.0 + 100.0 * np.sin(t)
    for j in M.set_point_jumps(t, smooth, idx, 0.1):
        assert j["ratio"] <= 1.05
    jumped = smooth + np.where(t >= 0.5, 5.0, 0.0)  # a 5 motor rad jump at the first switch
    out = M.set_point_jumps(t, jumped, idx, 0.1)
    assert out[0]["ratio"] > 5.0  # increment ~5.5 against ~0.5 nearby
    assert out[1]["ratio"] <= 1.05


def test_tracking_errors_from_a_log_like_object():
    class Log:
        t = _grid(1.0)
        signals = {}

        def __getitem__(self, name):
            n = self.t.size
            if name == "state":
                x = np.zeros((8, n))
                x[0] = 50.0 + 0.2
                x[1] = 270.0 - 0.1 * np.sin(2 * np.pi * self.t)
                x[5] = -0.1 * 2 * np.pi * np.cos(2 * np.pi * self.t)
                return x
            if name == "ankle_reference":
                return np.vstack([np.full(n, 50.0), np.zeros(n), np.zeros(n)])
            if name == "trunk_motor_reference":
                return np.vstack([np.full(n, 270.0), np.zeros(n), np.zeros(n)])
            raise KeyError(name)

    te = M.tracking_errors(Log())
    np.testing.assert_allclose(te["e"][0], 0.2, atol=1e-12)
    stats = M.tracking_error_stats(Log())
    assert stats["ankle"]["rms_motor_rad"] == pytest.approx(0.2)
    assert stats["trunk"]["rms_motor_rad"] == pytest.approx(0.1 / math.sqrt(2), rel=2e-3)
    assert stats["trunk"]["max_abs_motor_rad"] == pytest.approx(0.1, rel=1e-4)


def test_bad_inputs_raise():
    with pytest.raises(ValueError):
        M.stability_margin([0.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError):
        M.rms([0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="window"):
        M.stability_margin([0.0, 1.0], [0.0, 1.0], 0.0, 5.0, 6.0)


def test_running_mean_is_the_level_a_sinusoid_oscillates_about():
    t = np.arange(0.0, 4.0, 0.001)
    y = 0.3 + np.sin(2 * np.pi * 0.5 * t)
    m = M.running_mean(t, y, 2.0)  # one period
    assert np.all(np.isnan(m[:1999])) and np.isfinite(m[1999])
    np.testing.assert_allclose(m[1999:], 0.3, atol=1e-9)
