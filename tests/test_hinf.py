"""Outer-loop H-infinity design (paper section 7, eqs. 9-17): models, conventions, synthesis."""

import warnings

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose
from roots import assert_same_roots

from biped_zmp.design import hinf
from biped_zmp.paper import equations as pm

W = np.logspace(-2, 3, 400)  # rad/s, for frequency-response comparisons


def freq(sys, w=W):
    return np.asarray(sys(1j * np.asarray(w))).ravel()


def bode_form(zeros, poles, gain):
    """The *other* reading of the printed gain: K prod(1 - s/z) / (s^m prod(1 - s/p))."""
    zeros = np.asarray(zeros, dtype=complex)
    nonzero = np.asarray([p for p in poles if p != 0], dtype=complex)
    m = len(poles) - len(nonzero)
    num = np.real(np.poly(zeros) / np.prod(-zeros))
    den = np.polymul(np.real(np.poly(nonzero) / np.prod(-nonzero)), [1.0] + [0.0] * m)
    return ct.tf(gain * num, den)


@pytest.fixture(scope="module")
def design():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # grid / system_norm disagreement
        return hinf.synthesize()


@pytest.fixture(scope="module")
def printed_costs():
    gpe = pm.plant_gpe()
    return {
        name: hinf.mixed_sensitivity_cost(gpe, c)
        for name, c in (("eq15", pm.controller_eq15()), ("eq16", pm.controller_eq16()))
    }


# --------------------------------------------------------------------------- paper models
def test_plant_dc_gains_and_scaling():
    gp, gpe = pm.plant_gp(), pm.plant_gpe()
    assert_allclose(gp.dcgain(), -144.1 / 1.185e6, rtol=1e-12)  # eq. 9: -1.216e-4
    assert_allclose(hinf.OuterLoopScaling().gain, 740.0 / 0.27, rtol=1e-12)  # eq. 11
    assert_allclose(gpe.dcgain(), 740.0 / 0.27 * -144.1 / 1.185e6, rtol=1e-12)
    assert_allclose(gpe.dcgain(), -0.33328, rtol=1e-4)
    # eq. 11 prints 2.75e3 for Du/De = 740/0.27 = 2740.7: 0.34 % apart
    assert_allclose(pm.G_PE_PRINTED_GAIN / hinf.OuterLoopScaling().gain, 1.00338, rtol=1e-5)
    assert_allclose(np.sort(gp.zeros().real), [-4.5050832, 4.5050832], rtol=1e-7)  # eq. 9
    assert gp.input_labels == ["trunk_motor_angle"] and gp.output_labels == ["zmp"]
    assert gpe.input_labels == ["trunk_motor_angle_scaled"]
    assert gpe.output_labels == ["zmp_scaled"]
    assert_allclose(freq(hinf.OuterLoopScaling().scaled_plant(gp)), freq(gpe), rtol=1e-12)


def test_uncertainty_weight_eq10():
    wg = pm.uncertainty_weight_wg()
    assert_allclose(wg.dcgain(), 1441.0 / 2401.0, rtol=1e-12)  # eq. 10: 60 % at DC
    assert_allclose(abs(complex(wg(1e6j))), 14.8, rtol=1e-4)  # eq. 10: 14.8 at high frequency
    assert np.all(wg.poles().real < 0) and np.all(wg.zeros().real < 0)


@pytest.mark.parametrize(
    "params",
    [hinf.PerformanceWeightParameters(), hinf.PerformanceWeightParameters(2.0, 1 / 200, 4.0)],
)
def test_performance_weight_from_parameters_is_eq13(params):
    wp = params.transfer_function()
    # eq. 13: W_P = (0.5 s + 4)/(s + 0.02)
    assert_allclose(wp.num[0][0], [0.5, 4.0], rtol=1e-12)
    assert_allclose(wp.den[0][0], [1.0, 0.02], rtol=1e-12)
    assert_allclose(freq(wp), freq(pm.performance_weight_wp_printed()), rtol=1e-12)
    assert_allclose(wp.dcgain(), 200.0, rtol=1e-12)  # 1/A_t


def test_paper_weights_dataclass():
    w = hinf.MixedSensitivityWeights.paper()
    assert w.w_u == 0.15  # eq. 12
    assert_allclose(freq(w.w_g), freq(pm.uncertainty_weight_wg()), rtol=1e-12)
    assert_allclose(freq(w.w_p), freq(pm.performance_weight_wp_printed()), rtol=1e-12)


def test_printed_controllers_zpk():
    z15, p15, k15 = hinf.zpk_data(pm.controller_eq15())
    assert_allclose(k15, -4.015, rtol=1e-9)  # eq. 15
    assert_same_roots(p15, pm.EQ15_POLES, atol=1e-6)
    assert len(z15) == 8 and len(p15) == 9
    z16, p16, k16 = hinf.zpk_data(pm.controller_eq16())
    assert_allclose(k16, -4.015, rtol=1e-9)  # eq. 16
    assert_same_roots(z16, pm.EQ16_ZEROS, atol=1e-6)
    # eq. 17: the speed set point is s C_red = K_red N_red / D_red
    assert_allclose(
        freq(hinf.speed_form(pm.controller_eq16())), freq(pm.controller_eq16_speed()), rtol=1e-8
    )


# ----------------------------------------------------------- conventions (decided by numbers)
@pytest.mark.parametrize("name, slowest", [("eq15", -1.249), ("eq16", -1.158)])
def test_printed_controllers_need_error_zmp_minus_ref(name, slowest, printed_costs):
    controller = {"eq15": pm.controller_eq15(), "eq16": pm.controller_eq16()}[name]
    ours = printed_costs[name]
    assert ours.stable
    assert_allclose(ours.closed_loop_poles.real.max(), slowest, atol=2e-3)
    other = hinf.mixed_sensitivity_cost(
        pm.plant_gpe(), controller, error_convention=hinf.REF_MINUS_ZMP
    )
    assert not other.stable
    assert other.closed_loop_poles.real.max() > 0.69  # a pole at Re ~ +0.70 rad/s


@pytest.mark.parametrize("name, cost", [("eq15", 3.9441), ("eq16", 4.0413)])
def test_printed_controllers_cost(name, cost, printed_costs):
    c = printed_costs[name]
    # computed here (the paper prints no cost): stacked norm of eq. 14 on G_Pe = 2740.7 G_P
    assert_allclose(c.stacked.value, cost, rtol=1e-3)
    assert_allclose(c.stacked.grid_peak, c.stacked.value, rtol=1e-2)
    for chk in (c.w_g_t, c.w_p_s, c.w_u_c_s):
        assert_allclose(chk.grid_peak, chk.value, rtol=1e-2)
    assert c.w_g_t.value > 1.0  # the small-gain robust-stability test fails for the W_G set


@pytest.mark.parametrize("controller", [pm.controller_eq15(), pm.controller_eq16()])
def test_printed_controllers_are_for_the_scaled_plant(controller):
    # On the unscaled G_P the printed controller is 2740x too weak: |S| ~ 1, ||W_P S|| ~ W_P(0)
    c = hinf.mixed_sensitivity_cost(pm.plant_gp(), controller, grid=np.logspace(-3, 3, 600))
    assert c.w_p_s.value > 190.0
    # (Du/De) C on G_P is the same loop as C on G_Pe
    cu = hinf.unscaled_controller(controller)
    assert cu.input_labels == ["zmp_error"] and cu.output_labels == ["trunk_motor_angle"]
    assert_allclose(
        freq(ct.ss(pm.plant_gp()) * cu), freq(ct.ss(pm.plant_gpe()) * ct.ss(controller)), rtol=1e-9
    )


def test_printed_gain_multiplies_monic_factors():
    c15, c16 = pm.controller_eq15(), pm.controller_eq16()
    w = np.logspace(-1, 2, 300)
    rel = np.abs(freq(c15, w) - freq(c16, w)) / np.abs(freq(c15, w))
    # Fig. 18: full and reduced controllers agree closely
    assert np.median(rel) < 0.05 and rel.max() < 0.25
    # same low-frequency asymptote: eq. 15 ~ 151.5 * 0.02 / s, eq. 16 ~ 3.01 / s
    assert_allclose(c15.dcgain().real * 0.02, 3.03, rtol=1e-2)
    assert_allclose(abs(complex(c16(1e-4j))) * 1e-4, 3.01, rtol=1e-2)
    # the DC-gain (Bode-form) reading makes the pair disagree by ~50x and eq. 15 useless
    b15 = bode_form(pm.EQ15_ZEROS, pm.EQ15_POLES, -4.015)
    b16 = bode_form(pm.EQ16_ZEROS, pm.EQ16_POLES, -4.015)
    assert np.median(np.abs(freq(b15, w) - freq(b16, w)) / np.abs(freq(b15, w))) > 10
    for conv in (hinf.ZMP_MINUS_REF, hinf.REF_MINUS_ZMP):
        cost = hinf.mixed_sensitivity_cost(
            pm.plant_gpe(), b15, error_convention=conv, grid=np.logspace(-3, 3, 600)
        )
        assert (not cost.stable) or cost.stacked.value > 50


@pytest.mark.parametrize("convention", [hinf.ZMP_MINUS_REF, hinf.REF_MINUS_ZMP])
def test_printed_reduced_controller_output_is_an_angle(convention):
    # Integrating C_red once more (C_red as a speed) destabilizes the loop for either sign.
    as_speed = ct.ss(pm.controller_eq16()) * ct.ss(ct.tf([1.0], [1.0, 0.0]))
    assert not hinf.mixed_sensitivity_cost(
        pm.plant_gpe(), as_speed, error_convention=convention
    ).stable


# ---------------------------------------------------------------------------- our design
def test_design_is_stable_with_finite_gamma(design, printed_costs):
    assert design.stable and np.all(design.closed_loop_poles.real < 0)
    assert np.isfinite(design.gamma)
    # gamma_opt by its definition (Glover-Doyle's test at a fixed level, sb10ad): a stabilizing
    # controller reaches 1.001 gamma_opt and none reaches 0.999 gamma_opt.
    hinf.synthesize(gamma_level=1.001 * design.gamma)
    with pytest.raises(RuntimeError, match="gamma_level"):
        hinf.synthesize(gamma_level=0.999 * design.gamma)
    assert design.gamma < printed_costs["eq15"].stacked.value  # the printed one is suboptimal
    assert design.order == 9  # as eq. 15: plant (4) + W_G (4) + W_P (1)
    assert design.controller.input_labels == ["zmp_error_scaled"]
    assert design.controller.output_labels == ["trunk_motor_angle_scaled"]


def test_design_peaks_grid_vs_system_norm(design):
    cost = design.cost
    for chk in (cost.w_g_t, cost.w_p_s, cost.w_u_c_s, cost.stacked):
        assert_allclose(chk.grid_peak, chk.value, rtol=1e-2)
    # mixsyn's gamma bounds the stacked norm (up to its bisection tolerance)
    assert design.gamma * (1 + 1e-4) >= max(cost.peaks)
    assert design.gamma * (1 + 1e-4) >= cost.stacked.value
    assert_allclose(cost.stacked.value, design.gamma, rtol=1e-3)


def test_robust_stability_and_performance_are_the_costs_numbers(design):
    gpe = pm.plant_gpe()
    for c in (design.controller, pm.controller_eq16(), -design.controller):  # the last unstable
        cost = hinf.mixed_sensitivity_cost(gpe, c)
        got = hinf.robust_stability_and_performance(gpe, c)
        assert got == (cost.w_g_t, cost.w_p_s, cost.stable)
    assert not cost.stable


def test_design_structure_matches_eq15(design):
    z, p, _ = hinf.zpk_data(design.controller)
    # like eq. 15: a pole at W_P's pole -0.02 and zeros at W_G's poles (-6.47+-2.68j, -2.68+-6.47j)
    assert np.min(np.abs(p - (-0.02))) < 1e-5
    for pole in pm.uncertainty_weight_wg().poles():
        assert np.min(np.abs(z - pole)) < 1e-2
    for eq15_zero in (-6.47 + 2.68j, -2.68 + 6.47j):
        assert np.min(np.abs(z - eq15_zero)) < 0.02


def test_design_convention_matches_printed(design):
    # Same sign convention as eqs. 15/16: similar response at the crossover (1 rad/s), and the
    # other sign destabilizes our loop too.
    c_ours, c15 = complex(design.controller(1j)), complex(pm.controller_eq15()(1j))
    assert abs(np.angle(c_ours / c15)) < np.deg2rad(30)
    other = hinf.mixed_sensitivity_cost(
        pm.plant_gpe(), design.controller, error_convention=hinf.REF_MINUS_ZMP
    )
    assert not other.stable


def test_suboptimal_level_tames_the_fast_pole(design):
    sub = hinf.synthesize(gamma_level=1.01 * design.gamma)
    assert sub.stable and sub.gamma_optimal is None
    assert sub.cost.stacked.value <= sub.gamma * (1 + 1e-6)
    assert np.max(np.abs(design.controller.poles())) > 1e8  # optimum: Riccati near-singular
    assert np.max(np.abs(sub.controller.poles())) < 2e3


def test_unscaled_controller_of_design(design):
    cu = hinf.unscaled_controller(design)
    assert cu.input_labels == ["zmp_error"] and cu.output_labels == ["trunk_motor_angle"]
    assert_allclose(freq(cu), 740.0 / 0.27 * freq(design.controller), rtol=1e-9)
    assert_allclose(
        freq(ct.ss(pm.plant_gp()) * cu), freq(ct.ss(pm.plant_gpe()) * design.controller), rtol=1e-9
    )


# ----------------------------------------------------------------------------- bad input
WG, WP = pm.uncertainty_weight_wg(), pm.performance_weight_wp_printed()


@pytest.mark.parametrize(
    "w_g, w_p, w_u, match",
    [
        (ct.tf([1, 1], [1, -1]), WP, 0.15, "W_G must be stable"),
        (ct.tf([1, -1], [1, 1]), WP, 0.15, "W_G must be minimum phase"),
        (ct.tf([1], [1, 1]), WP, 0.15, "W_G must be biproper"),
        (WG, ct.tf([0.5, -4], [1, 0.02]), 0.15, "W_P must be minimum phase"),
        (WG, ct.tf([0.5, 4], [1, 0]), 0.15, "W_P must be stable"),
        (WG, ct.tf([1, 0.5, 4], [1, 0.02]), 0.15, "W_P is improper"),
        (WG, WP, -0.15, "W_u must be a finite positive"),
        (WG, WP, 0.0, "W_u must be a finite positive"),
        (WG, WP, "0.15", "W_u must be a positive scalar or a SISO weight"),
        (WG, WP, ct.tf(-0.15, 1), "W_u must be a finite positive"),
        (WG, WP, ct.tf([0.1, -1.0], [0.01, 1.0]), "W_u must be minimum phase"),
        (WG, WP, ct.tf([1.0], [0.01, 1.0]), "W_u must be biproper"),
        (WG, WP, ct.tf([0.1, 1.0], [0.01, -1.0]), "W_u must be stable"),
        (WG, WP, ct.tf([-0.1, -1.0], [0.01, 1.0]), "W_u must have a finite positive DC gain"),
    ],
)
def test_bad_weights(w_g, w_p, w_u, match):
    with pytest.raises(ValueError, match=match):
        hinf.validate_weights(w_g, w_p, w_u)
    with pytest.raises(ValueError, match=match):
        hinf.MixedSensitivityWeights(w_g, w_p, w_u)


def test_static_control_weight_is_eq12s_scalar():
    """A static LTI W_u is eq. 12's constant, stored as the float."""
    w = hinf.MixedSensitivityWeights(WG, WP, ct.tf(0.15, 1))
    assert w.w_u == 0.15 and isinstance(w.w_u, float) and w.w_u_is_constant


def test_strictly_proper_performance_weight_is_allowed():
    hinf.validate_weights(WG, ct.tf([4.0], [1.0, 0.02]), 0.15)


def test_bad_performance_parameters():
    with pytest.raises(ValueError, match="peak_sensitivity"):
        hinf.PerformanceWeightParameters(peak_sensitivity=-2.0)


@pytest.mark.parametrize(
    "plant, error, match",
    [
        (
            ct.ss([[1.0, 0.0], [0.0, -1.0]], [[0.0], [1.0]], [[1.0, 1.0]], [[0.0]]),
            ValueError,
            "not stabilizable",
        ),
        (
            ct.ss([[1.0, 0.0], [0.0, -1.0]], [[1.0], [1.0]], [[0.0, 1.0]], [[0.0]]),
            ValueError,
            "not detectable",
        ),
        (ct.tf([1.0, 0.0, 0.0], [1.0, 1.0]), ValueError, "improper"),
        (ct.tf([1.0], [1.0, 0.0]), RuntimeError, "mixsyn failed.*imaginary axis"),  # integrator
    ],
)
def test_bad_plants(plant, error, match):
    with pytest.raises(error, match=match):
        hinf.synthesize(plant)


def test_gamma_level_below_optimum_fails():
    with pytest.raises(RuntimeError, match="gamma_level"):
        hinf.synthesize(gamma_level=2.0)  # optimum is 2.574


def test_grid_peak_sees_a_peak_above_the_default_grid():
    # A resonance at 1e5 rad/s, zeta 0.01: peak 1 / (2 zeta sqrt(1 - zeta^2)) = 50.0025 (the
    # closed form of a second-order low-pass), a decade above DEFAULT_GRID_RAD_S's top.
    wn, zeta = 1e5, 0.01
    sys = ct.tf([wn**2], [1, 2 * zeta * wn, wn**2])
    chk = hinf.hinf_norm_checked(sys)
    closed_form = 1.0 / (2 * zeta * np.sqrt(1 - zeta**2))
    assert chk.value == pytest.approx(closed_form, rel=1e-6)
    assert chk.grid_peak == pytest.approx(closed_form, rel=1e-6)
    assert chk.peak_frequency_rad_s == pytest.approx(wn * np.sqrt(1 - 2 * zeta**2), rel=1e-4)


def test_covering_grid_keeps_the_grid_and_reaches_past_the_poles():
    grid = hinf.DEFAULT_GRID_RAD_S
    wide = hinf.covering_grid(grid, np.array([-8.5e7, -0.0096]))
    assert np.all(np.diff(wide) > 0)
    assert wide[0] <= 0.00096 * 1.0001 and wide[-1] >= 8.5e8 * 0.9999
    inside = (wide >= grid[0]) & (wide <= grid[-1])
    assert np.array_equal(wide[inside], grid)
    assert np.array_equal(hinf.covering_grid(grid, np.array([-1.0, -10.0])), grid)
