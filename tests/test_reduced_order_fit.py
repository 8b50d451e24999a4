"""Eq. 2 on logged runs, and against the linearised full prototype."""

import dataclasses

import control as ct
import numpy as np
import pytest

from biped_zmp.model.calibrations import calibrated_prototype
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.reduced_order_zmp import eq2_zmp, trunk_eq2_coefficients
from biped_zmp.paper import equations as paper
from biped_zmp.pipeline.reduced_order import fitted_eq2
from biped_zmp.sysid.linearize import OperatingPoint, linearize_prototype
from biped_zmp.sysid.reduced_order import (
    central_difference,
    eq2_prediction,
    eq2_transfer_function,
    eq2_uncertain_model,
    fit_trunk_eq2,
    uncertainty_ratio,
    validity_band,
)


def _sweep(params, t):
    centre = params.trunk_smart.motor_angle_centre_rad
    # Two frequencies so that gamma, gamma_dot^2 and gamma_ddot are not collinear.
    gamma = centre + 8 * np.sin(2.0 * t) + 3 * np.sin(7.0 * t)
    speed = 16 * np.cos(2.0 * t) + 21 * np.cos(7.0 * t)
    return gamma, speed


def test_the_fit_recovers_eq2_from_its_own_output():
    params = PrototypeParams()
    t = np.linspace(0.0, 6.0, 6001)
    gamma, speed = _sweep(params, t)
    acc = central_difference(t, speed)
    ankle = params.ankle_smart.motor_angle_centre_rad
    zmp = np.array(
        [eq2_zmp(params, (ankle, g), (0.0, s), (0.0, a)) for g, s, a in zip(gamma, speed, acc)]
    )
    fit = fit_trunk_eq2(t, gamma, speed, zmp)
    # +-11 motor rad about the centre, where alpha_i(gamma) are nearly constant.
    centre = trunk_eq2_coefficients(params)
    for name in ("alpha_1", "alpha_3"):
        assert getattr(fit.coefficients, name) == pytest.approx(getattr(centre, name), rel=2e-3), (
            name
        )
    assert fit.coefficients.zero_rad_s == pytest.approx(centre.zero_rad_s, rel=2e-3)
    assert fit.rms_residual < 0.02 * np.std(zmp)
    prediction = eq2_prediction(fit.coefficients, gamma, speed, acc)
    assert np.sqrt(np.mean((prediction - zmp) ** 2)) == pytest.approx(fit.rms_residual, rel=1e-6)


def test_central_difference_is_exact_on_a_parabola():
    t = np.sort(np.random.default_rng(1).uniform(0, 1, 50))
    np.testing.assert_allclose(central_difference(t, 3 * t**2)[1:-1], 6 * t[1:-1], rtol=1e-9)


@pytest.mark.parametrize(
    "call, field",
    [
        (
            lambda t: fit_trunk_eq2(t, np.full_like(t, 270.0), np.zeros_like(t), np.zeros_like(t)),
            "trunk_motor_rad",
        ),
        (lambda t: fit_trunk_eq2(t[::-1], t, t, t), "t = "),
        (lambda t: fit_trunk_eq2(t, t, t, t, skip_s=-1.0), "skip_s"),
    ],
)
def test_bad_runs_are_refused_with_the_field_named(call, field):
    with pytest.raises(ValueError, match=field):
        call(np.linspace(0, 1, 100))


# --- eq. 2 against the linearised full prototype (Caballero et al. 2004, sec. 4, Fig. 6) -----

OMEGA_RAD_S = np.logspace(-1, np.log10(30.0), 120)  # the band of eq. 10's cover, sec. 7.2


@pytest.fixture(scope="module")
def linearized():
    centre = PrototypeParams().trunk_smart.motor_angle_centre_rad
    return {
        offset: linearize_prototype(OperatingPoint(trunk_motor_rad=centre + offset))
        for offset in (0.0, 250.0)
    }


@pytest.mark.parametrize("offset", [0.0, 250.0])
def test_the_full_prototype_is_inside_eq2_with_eq10s_uncertainty(linearized, offset):
    params = PrototypeParams()
    trunk = params.trunk_smart.motor_angle_centre_rad + offset
    nominal = eq2_transfer_function(trunk_eq2_coefficients(params, trunk))
    ratio = uncertainty_ratio(
        linearized[offset].trunk_to_zmp, nominal, paper.uncertainty_weight_wg(), OMEGA_RAD_S
    )
    assert ratio.max() < 1.0
    # The largest excursion is the trunk's structural mode (about 26 rad/s), which eq. 2's
    # rigid links do not have.
    assert 20.0 < OMEGA_RAD_S[np.argmax(ratio)] < 30.0


def test_eq2_holds_below_the_structural_mode_and_fails_near_it(linearized):
    params = PrototypeParams()
    nominal = eq2_transfer_function(trunk_eq2_coefficients(params))
    low, high = validity_band(linearized[0.0].trunk_to_zmp, nominal, OMEGA_RAD_S, tolerance=0.2)
    assert low == OMEGA_RAD_S[0]
    assert 2.0 < high < 20.0


def test_linearised_eq2_is_drakes_linearize_of_the_rigid_limit():
    """Joints 1000x stiffer move the structural modes to about 830 rad/s: below 10 rad/s the
    linearised prototype is then eq. 2 through the filter, to the mode's (w/830)^2."""
    params = PrototypeParams()
    stiff = dataclasses.replace(
        params,
        ankle_compliance=dataclasses.replace(
            params.ankle_compliance,
            stiffness_N_m_per_rad=1e3 * params.ankle_compliance.stiffness_N_m_per_rad,
        ),
        trunk_compliance=dataclasses.replace(
            params.trunk_compliance,
            stiffness_N_m_per_rad=1e3 * params.trunk_compliance.stiffness_N_m_per_rad,
        ),
    )
    omega = np.logspace(-1, 1, 30)
    rigid = linearize_prototype(params=stiff).trunk_to_zmp
    nominal = eq2_transfer_function(trunk_eq2_coefficients(params))
    ratio = uncertainty_ratio(rigid, nominal, ct.tf([1.0], [1.0]), omega)
    assert ratio.max() < 2e-3


def test_the_uncertain_model_closes_to_the_set_eq10_describes():
    nominal = eq2_transfer_function(trunk_eq2_coefficients())
    uncertain = eq2_uncertain_model(nominal)
    assert list(uncertain.input_labels) == ["trunk_motor_angle", "uncertainty_in"]
    # The blocks of [[P, P], [W_G, 0]]: closing w = Delta z gives P (1 + W_G Delta).
    w = OMEGA_RAD_S[::10]
    response = np.asarray(ct.frequency_response(uncertain, w).complex)
    p = np.asarray(ct.frequency_response(nominal, w).complex).reshape(-1)
    wg = np.asarray(ct.frequency_response(paper.uncertainty_weight_wg(), w).complex).reshape(-1)
    np.testing.assert_allclose(response[0, 0], p, rtol=1e-9)  # u -> zmp
    np.testing.assert_allclose(response[0, 1], p, rtol=1e-9)  # w -> zmp
    np.testing.assert_allclose(response[1, 0], wg, rtol=1e-9)  # u -> z
    np.testing.assert_allclose(np.abs(response[1, 1]), 0.0, atol=1e-12)


# Measured zero of the two-sine fit against eq. 9's 4.505 rad/s: 4.51 under the ankle-
# coefficient calibration, 4.37 (-3.0 %) under the printed-ratio default, whose linearization
# still has 4.5045 (docs/calibration.md): the shift comes from the closed-inner-loop run.
@pytest.mark.parametrize(
    "calibration, zero_tolerance", [("ankle_coefficient", 0.01), ("printed_ratio", 0.04)]
)
def test_least_squares_on_the_full_prototype_finds_eq9s_zero_and_the_compliant_gain(
    calibration, zero_tolerance
):
    """Fitted to a two-sine trunk run of the full prototype, eq. 2 has eq. 9's zero; its
    alpha_1 is the rigid one raised by the trunk compliance, 1/(1 - m2 g lc2 / k2)."""
    params = calibrated_prototype(calibration)
    fit = fitted_eq2(params, band_rad_s=5.5)
    rigid = trunk_eq2_coefficients(params)
    c3, _, minus_c0 = paper.G_P_NUM
    assert fit.coefficients.zero_rad_s == pytest.approx(np.sqrt(-minus_c0 / c3), rel=zero_tolerance)
    trunk = params.trunk
    ratio = (
        trunk.mass_kg
        * params.gravity_m_per_s2
        * trunk.com_distance_m
        / (params.trunk_compliance.stiffness_N_m_per_rad)
    )
    assert fit.coefficients.alpha_1 / rigid.alpha_1 == pytest.approx(1 / (1 - ratio), rel=0.03)
