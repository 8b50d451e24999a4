"""The controller's estimated model reproduces the printed expressions (Caballero et al. 2004,
sec. 8, eq. 3)."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff

from biped_zmp.paper.estimated_model import EstimatedMotorModel

# Configurations: centre, +-200 motor rad on both motors, and mixed.
CONFIGS = [
    (50.0, 270.0),
    (250.0, 470.0),
    (-150.0, 70.0),
    (250.0, 70.0),
    (-150.0, 470.0),
    (120.0, 300.0),
]


def printed(g1, g2):
    """The sec. 8 formulas typed in again from the paper, independently of the module."""
    c1, c2 = math.cos((g1 - 50) / 236), math.cos((g2 - 270) / 236)
    s1, s2 = math.sin((g1 - 50) / 236), math.sin((g2 - 270) / 236)
    C = np.diag([c1, c2])
    psi = 200.25 * (C @ np.array([[1.0e-6, 1.7e-6], [1.7e-6, 3.0e-6]]) @ C) + 200.25 * np.diag(
        [2.6e-6, 2.6e-6]
    )
    phi = np.diag([3.9e-2, 3.9e-2])
    ups = (
        200.25
        / 236**2
        * (
            np.diag([c1 / 6, c2 / 2])
            @ np.array([[2.9375, 1.2812], [1.2812, 0.5938]])
            @ np.diag([s1 / 6, s2 / 2])
        )
    )
    q1, q2 = s1 / 6, s2 / 2
    th1, th2 = q1, q1 + q2
    delta = -200.25 * (
        C
        @ np.array([[0.167, 0.167], [0.0, 0.5]])
        @ np.array([20.84 / 236 * math.sin(th1), 13.49 / 236 * math.sin(th2)])
    )
    return psi, phi, ups, delta, np.array([q1, q2]), np.array([th1, th2])


@pytest.mark.parametrize("gamma", CONFIGS)
def test_matrices_match_printed_formulas(gamma):
    m = EstimatedMotorModel()
    psi, phi, ups, delta, q, th = printed(*gamma)
    assert_allclose(m.inertia_matrix(gamma), psi, rtol=1e-13, atol=0)
    assert_allclose(m.damping_matrix(), phi, rtol=0, atol=0)
    assert_allclose(m.quadratic_matrix(gamma), ups, rtol=1e-13, atol=1e-20)
    assert_allclose(m.gravity_vector(gamma), delta, rtol=1e-13, atol=1e-16)
    assert_allclose(m.joint_angles(gamma), q, rtol=1e-14, atol=1e-17)
    assert_allclose(m.link_angles(gamma), th, rtol=1e-14, atol=1e-17)


def test_centre_values_by_hand():
    m = EstimatedMotorModel()
    c = (50.0, 270.0)
    # 200.25 * ([[1.0, 1.7], [1.7, 3.0]] + 2.6 I) * 1e-6, worked by hand.
    assert_allclose(
        m.inertia_matrix(c), [[7.209e-4, 3.40425e-4], [3.40425e-4, 1.12140e-3]], rtol=1e-12
    )
    assert_allclose(m.quadratic_matrix(c), np.zeros((2, 2)), atol=0)  # sin(0) = 0
    assert_allclose(m.gravity_vector(c), [0.0, 0.0], atol=0)  # theta = 0
    assert_allclose(m.joint_angles(c), [0.0, 0.0], atol=0)


def test_trunk_only_offset_by_hand():
    # gamma = (50, 270 + 236 * pi/6): crank pi/6, c2 = sqrt(3)/2, s2 = 1/2, q2 = 1/4,
    # theta = (0, 1/4).
    m = EstimatedMotorModel()
    g = (50.0, 270.0 + 236.0 * math.pi / 6)
    c2 = math.sqrt(3) / 2
    assert_allclose(m.joint_angles(g), [0.0, 0.25], atol=1e-15)
    assert_allclose(m.link_angles(g), [0.0, 0.25], atol=1e-15)
    # Psi_22 = 200.25 (3.0e-6 * 3/4 + 2.6e-6); Psi_12 = 200.25 * 1.7e-6 * c2.
    assert_allclose(m.inertia_matrix(g)[1, 1], 200.25 * (2.25e-6 + 2.6e-6), rtol=1e-12)
    assert_allclose(m.inertia_matrix(g)[0, 1], 200.25 * 1.7e-6 * c2, rtol=1e-12)
    # Delta: -200.25 * c_i * row_i . (0, 13.49/236 sin(1/4)).
    g2 = 13.49 / 236 * math.sin(0.25)
    assert_allclose(
        m.gravity_vector(g), [-200.25 * 0.167 * g2, -200.25 * c2 * 0.5 * g2], rtol=1e-12
    )
    # Upsilon: left diag(1/6, c2/2), right diag(0, 1/4): only the second column is non-zero.
    k = 200.25 / 236**2
    assert_allclose(
        m.quadratic_matrix(g),
        [[0.0, k / 6 * 1.2812 / 4], [0.0, k * c2 / 2 * 0.5938 / 4]],
        rtol=1e-12,
    )


def test_upsilon_keeps_printed_sign():
    """The derivative of q = a sin(x) would put a minus on Upsilon; the printed one has none."""
    m = EstimatedMotorModel()
    g = (250.0, 470.0)  # both cranks past centre: sin > 0, cos > 0
    assert np.all(m.quadratic_matrix(g) > 0)
    # Reflecting the printed link mass matrix through d^2q/dgamma^2 = -a sin / 236^2 gives
    # the opposite sign.
    c1, c2 = math.cos(200 / 236), math.cos(200 / 236)
    s1, s2 = math.sin(200 / 236), math.sin(200 / 236)
    J = np.diag([c1 / 6 / 236, c2 / 2 / 236])
    d2q = np.diag([-s1 / 6 / 236, -s2 / 2 / 236])
    derived = 200.25 * J @ np.array([[2.9375, 1.2812], [1.2812, 0.5938]]) @ d2q
    assert_allclose(m.quadratic_matrix(g), -derived, rtol=1e-12)


def test_autodiff_gradients_match_finite_differences():
    m = EstimatedMotorModel()
    g0 = np.array([180.0, 390.0])
    ad = InitializeAutoDiff(g0).ravel()
    assert isinstance(ad[0], AutoDiffXd)
    for fn in (m.gravity_vector, m.joint_angles, m.link_angles):
        out = fn(ad)
        assert out.dtype == object
        grad = ExtractGradient(out)
        assert_allclose(ExtractValue(out).ravel(), fn(g0), rtol=1e-14)
        h = 1e-4
        fd = np.column_stack([(fn(g0 + h * e) - fn(g0 - h * e)) / (2 * h) for e in np.eye(2)])
        assert_allclose(grad, fd, rtol=1e-6, atol=1e-12)
    psi = m.inertia_matrix(ad)
    assert psi.shape == (2, 2)
    assert_allclose(ExtractValue(psi), m.inertia_matrix(g0), rtol=1e-14)
    ups = m.quadratic_matrix(ad)
    assert_allclose(ExtractValue(ups), m.quadratic_matrix(g0), rtol=1e-14)


def test_motor_terms_is_the_matrix_forms():
    m = EstimatedMotorModel()
    t = m.motor_terms(250.0, 70.0)
    g = (250.0, 70.0)
    assert_allclose([[t.psi11, t.psi12], [t.psi21, t.psi22]], m.inertia_matrix(g), rtol=0)
    assert_allclose([[t.phi11, t.phi12], [t.phi21, t.phi22]], m.damping_matrix(), rtol=0)
    assert_allclose([[t.ups11, t.ups12], [t.ups21, t.ups22]], m.quadratic_matrix(g), rtol=0)
    assert_allclose([t.delta1, t.delta2], m.gravity_vector(g), rtol=0)


def test_defaults_are_printed_numbers_and_frozen():
    m = EstimatedMotorModel()
    assert m.torque_to_voltage_V_per_N_m == 200.25
    assert m.gear_ratio == 236.0
    assert m.motor_centre_rad == (50.0, 270.0)
    assert m.quadratic_mass_matrix_kg_m2 == ((2.9375, 1.2812), (1.2812, 0.5938))
    assert m.gravity_jacobian == ((0.167, 0.167), (0.0, 0.5))
    assert m.gravity_torque_N_m == (20.84, 13.49)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.gear_ratio = 100.0


def test_scaled_inertia_scales_psi_only():
    m = EstimatedMotorModel()
    g = (120.0, 300.0)
    m3 = m.scaled_inertia(3.0)
    assert_allclose(m3.inertia_matrix(g), 3.0 * m.inertia_matrix(g), rtol=1e-14)
    assert_allclose(m3.gravity_vector(g), m.gravity_vector(g), rtol=0)
    assert_allclose(m3.quadratic_matrix(g), m.quadratic_matrix(g), rtol=0)


@pytest.mark.parametrize(
    "field, value",
    [
        ("gear_ratio", 0.0),
        ("torque_to_voltage_V_per_N_m", -1.0),
        ("rotor_inertia_kg_m2", 0.0),
        ("joint_amplitude_rad", (1 / 6,)),
        ("motor_centre_rad", (50.0, float("nan"))),
        ("gravity_jacobian", ((0.167, 0.167), (0.0,))),
    ],
)
def test_bad_fields_name_the_field(field, value):
    with pytest.raises(ValueError, match=f"EstimatedMotorModel.{field}"):
        EstimatedMotorModel(**{field: value})
