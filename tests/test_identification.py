"""Simulated identification and the nominal fit (Caballero et al. 2004, sec. 7.1, eq. 9)."""

import dataclasses
import math
import os

import control as ct
import numpy as np
import pytest

from biped_zmp.design.uncertainty import uncertainty_cover
from biped_zmp.paper import equations as pm
from biped_zmp.sysid.identification import (
    DEFAULT_FREQUENCIES_RAD_S,
    IdentificationResult,
    RigidFit,
    SineExperimentConfig,
    extract_harmonic,
    fit_denominator,
    fit_lag_group_delay,
    fit_nominal_model,
    fit_rigid_numerator,
    frd_response,
    identify_lti,
    identify_prototype,
    make_frd,
    run_prototype_sine_point,
)
from biped_zmp.sysid.linearize import linearize_prototype

EQ9_ZERO = math.sqrt(144.1 / 7.1)  # 4.505 rad/s, eq. 9


def _resp(sys, w):
    return np.asarray(ct.frequency_response(sys, np.atleast_1d(w)).complex).reshape(-1)


def _test_system():
    """Eq. 9 with a lightly damped mode at 26 rad/s (like the prototype's trunk mode)."""
    return pm.plant_gp() * ct.tf([26.0**2], [1.0, 2 * 0.08 * 26.0, 26.0**2])


# ----------------------------------------------------------------------- extractor
def test_extract_harmonic_exact_on_synthetic_signal():
    w = 3.0
    t = np.arange(0.0, 20.0, 1e-3)
    y = 0.3 + 2.0 * np.sin(w * t + 0.4) + 0.5 * np.sin(3 * w * t - 1.0)
    fit = extract_harmonic(t, y, w, t_start=5.0, n_periods=6)
    assert fit.phasor == pytest.approx(2.0 * np.exp(0.4j), abs=1e-9)
    assert fit.offset == pytest.approx(0.3, abs=1e-9)
    assert fit.harmonics[1] == pytest.approx(0.5 * np.exp(-1.0j), abs=1e-9)
    assert fit.fundamental_fraction == pytest.approx(4.0 / 4.25, rel=1e-3)
    assert fit.residual_fraction < 1e-9


def test_extract_harmonic_rejects_bad_input():
    t = np.linspace(0, 1, 100)
    with pytest.raises(ValueError, match="periods"):
        extract_harmonic(t, np.sin(t), 1.0, t_start=0.0)
    y = np.sin(10 * t)
    y[3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        extract_harmonic(t, y, 10.0, t_start=0.0)


def test_identification_recovers_known_linear_system_1pct_1deg():
    """The experiment + extractor on a known LTI (forced_response): within 1 % in gain and
    1 degree in phase at all 20 frequencies over 0.1-30 rad/s (same windows as the
    prototype sweep: 4 s settling, whole periods, at least 4 s)."""
    sys = _test_system()
    res = identify_lti(
        sys,
        amplitudes=(20.0,),
        frequencies_rad_s=DEFAULT_FREQUENCIES_RAD_S,
        samples_per_period=64,
        max_sample_period_s=0.02,
    )
    assert len(res.omega) >= 20 and res.omega[0] == pytest.approx(0.1)
    assert res.omega[-1] == pytest.approx(30.0)
    exact = _resp(sys, res.omega)
    for a in res.amplitudes:
        w, g = frd_response(res.families[a])
        ratio = g / exact
        assert np.max(np.abs(np.abs(ratio) - 1)) < 0.01
        assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 1.0
        assert isinstance(res.families[a], ct.FrequencyResponseData)
        assert res.families[a].input_labels == ["trunk_motor_angle"]
    assert np.all(res.fundamental_fraction > 0.99)


def test_identification_with_noise_still_within_tolerance():
    sys = _test_system()
    w = np.array([0.3, 3.0, 20.0])
    amp = 50.0
    out_amp = amp * np.abs(_resp(sys, w)).min()
    res = identify_lti(
        sys, amplitudes=(amp,), frequencies_rad_s=w, output_noise_std=0.05 * out_amp, seed=1
    )
    ratio = frd_response(res.families[amp])[1] / _resp(sys, w)
    assert np.max(np.abs(np.abs(ratio) - 1)) < 0.01
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 1.0


# ----------------------------------------------------------------------- the fits
@pytest.mark.parametrize("c3, c0", [(7.1, 144.1), (3.0, 300.0), (0.5, 10.0)])
def test_rigid_fit_recovers_known_coefficients_exactly(c3, c0):
    w = np.logspace(-1, math.log10(30), 20)
    data = c3 * (1j * w) ** 2 - c0
    fit = fit_rigid_numerator(data, w)
    assert fit.c3_normalised == pytest.approx(c3, rel=1e-10)
    assert fit.c0_normalised == pytest.approx(c0, rel=1e-10)
    assert fit.rhp_zero_rad_s == pytest.approx(math.sqrt(c0 / c3), rel=1e-10)
    # A unit-magnitude lag (all-pass) changes nothing; pooled FRDs neither.
    allpass = (1 - 1j * w * 0.02) / (1 + 1j * w * 0.02)
    frds = {k: make_frd(data * allpass, w) for k in range(3)}
    fit2 = fit_rigid_numerator(frds)
    assert fit2.c3_normalised == pytest.approx(c3, rel=1e-10)
    assert fit2.c0_normalised == pytest.approx(c0, rel=1e-10)


def test_denominator_fit_exact_on_eq9_data():
    w = np.logspace(-1, math.log10(30), 20)
    g = _resp(pm.plant_gp(), w)
    a0 = pm.G_P_DEN[-1]
    rigid = RigidFit(7.1 / a0, 144.1 / a0, (0.1, 30.0), 20, 0.0)
    den = fit_denominator(g, rigid, w)
    np.testing.assert_allclose(den, pm.G_P_DEN, rtol=1e-6)
    assert fit_lag_group_delay(g, rigid, w) == pytest.approx(93908 / 1.185e6, rel=0.02)
    # Eq. 9's procedure on exact eq. 9 data: numerator refitted on the four poles is exact.
    nominal = fit_nominal_model(g, w)
    np.testing.assert_allclose(nominal.numerator, pm.G_P_NUM, rtol=1e-9, atol=1e-9)
    cmp = nominal.comparison_with_eq9()
    for key in ("c3", "c0", "a3 (s^3)", "a0 (s^0)", "rhp_zero_rad_s"):
        assert abs(cmp[key]["relative_difference"]) < 1e-9, key
    # The pole-free first step sees the lag's magnitude above ~10 rad/s: same zero, but the
    # scale is off by a few per cent.
    assert nominal.rigid_without_lag.rhp_zero_rad_s == pytest.approx(EQ9_ZERO, rel=0.01)


# ----------------------------------------------------------------------- prototype
@pytest.fixture(scope="module")
def short_sweep(tmp_path_factory):
    """A short sweep on the nonlinear prototype: 2 amplitudes x 5 frequencies (~10 s)."""
    cfg = SineExperimentConfig(
        amplitudes_motor_rad=(20.0, 100.0),
        frequencies_rad_s=(1.5, 3.0, 6.0, 10.0, 20.0),
        settle_time_s=2.5,
        min_measure_time_s=1.5,
    )
    cache = tmp_path_factory.mktemp("ident_points")
    return cfg, cache, identify_prototype(cfg, cache_dir=cache, max_workers=2)


def test_prototype_points_match_two_input_linearization(short_sweep):
    """With both measured motor angles as inputs, Drake's linearization predicts the
    identified ZMP response within 1 % and 1 degree (A = 20 at 10 and 20 rad/s)."""
    _, _, res = short_sweep
    servo_model = linearize_prototype().servo_model
    for p in res.points:
        if p.amplitude_motor_rad != 20.0 or p.frequency_rad_s not in (10.0, 20.0):
            continue
        h = np.asarray(servo_model(1j * p.frequency_rad_s)).reshape(2)
        predicted = h[0] * p.ankle.phasor + h[1] * p.motor.phasor
        ratio = p.zmp.phasor / predicted
        assert abs(abs(ratio) - 1) < 0.01, (p.frequency_rad_s, ratio)
        assert abs(math.degrees(np.angle(ratio))) < 1.0, (p.frequency_rad_s, ratio)


def test_prototype_families_bounded_by_eq10_and_zero_close_to_eq9(short_sweep):
    """Calibration, short-sweep version (the full 0.1-30 rad/s sweep is the slow test below):
    every identified point lies inside eq. 10's cover of eq. 9, and the rigid fit's
    right-half-plane zero is within 10 % of eq. 9's."""
    _, _, res = short_sweep
    wg = np.abs(_resp(pm.uncertainty_weight_wg(), res.omega))
    gp = _resp(pm.plant_gp(), res.omega)
    for a in res.amplitudes:
        g = frd_response(res.families[a])[1]
        assert np.all(np.abs(g / gp - 1) < wg), (a, np.abs(g / gp - 1) / wg)
    fit = fit_nominal_model(res)
    assert fit.rhp_zero_rad_s == pytest.approx(EQ9_ZERO, rel=0.10)
    # the saturated points (inner loop behind its set point) were left out of the fit
    assert fit.rigid.n_points < res.omega.size * len(res.amplitudes)


def test_identification_cache_resumes(short_sweep):
    cfg, cache, res = short_sweep
    again = identify_prototype(cfg, cache_dir=cache, max_workers=1)
    assert np.all(again.wall_s == 0.0)
    np.testing.assert_allclose(again.response_array(), res.response_array(), rtol=0)
    npz = cache / "families.npz"
    res.save_npz(npz)
    loaded = IdentificationResult.load_npz(npz)
    np.testing.assert_allclose(loaded.response_array("servo"), res.response_array("servo"))


def test_kernel_sweep_points_match_the_drake_experiment():
    """The kernel backend against the Drake diagram (fixed-step RK2, the Drake default) at
    three (A, w) points through the band: G_ref and G_motor within 0.5 % and 0.3 deg.

    Why this tolerance: the kernel steps RK3 and the Drake experiment RK2, and
    ``docs/identification.md`` measured RK2 against error-controlled RK3 to 1.5e-3; beyond
    the integrator the saturated relay loop amplifies roundoff, so the two paths' chatter
    differs sample by sample and the harmonic fits scatter by about 1e-3 and 0.2 deg
    (measured: 2e-4-1.4e-3 and 0.01-0.13 deg at these points, the same scatter against a
    fixed-step RK3 Drake run)."""
    for a, w in ((20.0, 2.0), (50.0, 5.0), (100.0, 10.0)):
        cfg = SineExperimentConfig(
            amplitudes_motor_rad=(a,),
            frequencies_rad_s=(w,),
            settle_time_s=1.0,
            min_measure_time_s=1.0,
        )
        assert cfg.backend == "kernel"
        mine = run_prototype_sine_point(a, w, cfg)
        drake = run_prototype_sine_point(a, w, dataclasses.replace(cfg, backend="drake"))
        assert mine.simulated_s == drake.simulated_s
        for q in ("g_ref", "g_motor"):
            ratio = getattr(mine, q) / getattr(drake, q)
            assert abs(abs(ratio) - 1) < 5e-3, (a, w, q, ratio)
            assert abs(math.degrees(np.angle(ratio))) < 0.3, (a, w, q, ratio)
        # The set point is the same sinusoid on both (a source read at each sample).
        assert abs(mine.reference.phasor / drake.reference.phasor - 1) < 1e-9


def test_sweep_backend_is_checked():
    with pytest.raises(ValueError, match="backend"):
        SineExperimentConfig(backend="fast")
    with pytest.raises(ValueError, match="step_s"):
        SineExperimentConfig(step_s=0.45e-3)
    assert "RK3" in SineExperimentConfig().integration
    assert "runge_kutta2" in SineExperimentConfig(backend="drake", step_s=0.45e-3).integration


@pytest.mark.slow
def test_full_identification_calibration_claims(tmp_path):
    """Calibration on the full default sweep (3 amplitudes x 20 frequencies, about 5 min on 2
    cores): families bounded by eq. 10 everywhere on 0.1-30 rad/s; nominal's right-half-plane
    zero within 10 % of eq. 9's; the cover bounds every point."""
    # BIPED_ZMP_IDENTIFY_CACHE may point at an existing points/ directory (e.g. the one of
    # `analysis/identify.py`): finished points with the same settings are reused.
    cache = os.environ.get("BIPED_ZMP_IDENTIFY_CACHE") or tmp_path / "points"
    res = identify_prototype(SineExperimentConfig(), cache_dir=cache)
    assert len(res.amplitudes) >= 3 and res.omega.size >= 20
    wg = np.abs(_resp(pm.uncertainty_weight_wg(), res.omega))
    gp = _resp(pm.plant_gp(), res.omega)
    for a in res.amplitudes:
        g = frd_response(res.families[a])[1]
        assert np.all(np.abs(g / gp - 1) < wg), a
    fit = fit_nominal_model(res)
    assert fit.rhp_zero_rad_s == pytest.approx(EQ9_ZERO, rel=0.10)
    cover = uncertainty_cover(res.families, pm.plant_gp())
    assert cover.covers()
