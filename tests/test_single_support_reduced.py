"""The three-pendulum reduced ZMP model of single support (Caballero et al. 2004, sec. 4,
Fig. 4, eq. 2) against the full single-support plant."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd

from biped_zmp.design.single_support import servo_model
from biped_zmp.model.single_support import FLAT, SingleSupportModel
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.single_support_reduced import (
    SingleSupportReducedZmp,
    single_support_eq2,
    single_support_zmp,
    trunk_eq2,
)
from biped_zmp.model.smart import SmartLinkage

PARAMS = SingleSupportParams()


def _travel(index, n=7, fraction=0.9):
    lo, hi = SmartLinkage(PARAMS.smarts[index]).toggle_motor_angles
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    return np.linspace(mid - fraction * half, mid + fraction * half, n)


@pytest.mark.parametrize("index", [0, 1, 2])
def test_static_zmp_is_the_plant_at_rest_over_the_travel(index):
    model = SingleSupportModel(PARAMS)
    for value in _travel(index):
        gamma = list(PARAMS.motor_centres_rad)
        gamma[index] = value
        x = model.rest_state(gamma)
        out = model.evaluate(FLAT, x, (0.0, 0.0, 0.0), (0.0, 0.0))
        # At rest the ZMP does not depend on the voltage that holds the robot there.
        static = model.zmp(model.evaluate(FLAT, x, model.holding_voltage(x), (0.0, 0.0)))
        assert single_support_zmp(PARAMS, gamma, (0, 0, 0), (0, 0, 0)) == pytest.approx(
            static, abs=1e-12
        )
        assert single_support_eq2(PARAMS, gamma).zmp_static == pytest.approx(static, abs=1e-12)
        assert np.isfinite(model.zmp(out))


def test_exact_quotient_is_the_plants_true_zmp_in_motion():
    """Any state, any voltage: the plant's flat-foot ZMP is the pendulums' Mo / N with the
    plant's own motor accelerations."""
    model = SingleSupportModel(PARAMS)
    rng = np.random.default_rng(3)
    for _ in range(5):
        gamma = [c + d for c, d in zip(PARAMS.motor_centres_rad, rng.uniform(-150, 150, 3))]
        x = model.rest_state(gamma)
        x[5:] = rng.uniform(-60.0, 60.0, 3)
        out = model.evaluate(FLAT, x, rng.uniform(-8, 8, 3), (0.0, 0.0))
        gdd = out["xdot"][5:]
        assert single_support_zmp(PARAMS, gamma, x[5:], gdd, exact=True) == pytest.approx(
            model.zmp(out), abs=1e-10
        )


def test_eq2_linearisation_matches_the_plants_servo_model():
    c = single_support_eq2(PARAMS)
    servo = servo_model(PARAMS)
    np.testing.assert_allclose(c.alpha_1, servo.zmp_per_motor_rad, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(-c.alpha_3, servo.zmp_per_motor_rad_s2, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(servo.zmp_per_motor_rad_s, 0.0, atol=1e-12)
    trunk = trunk_eq2(PARAMS)
    # Eq. 9's shape c3 s^2 - c0 (c3, c0 > 0): alpha_1 = -c0, alpha_3 = -c3.
    assert trunk.alpha_1 < 0 and trunk.alpha_3 < 0
    assert trunk.zero_rad_s == pytest.approx(servo.trunk_zero_rad_s(), rel=1e-7)


def test_coefficients_are_the_derivatives_of_the_exact_zmp():
    gamma0 = (80.0, 300.0, 240.0)
    c = single_support_eq2(PARAMS, gamma0)
    z = np.zeros(3)
    h = 1e-3
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        d_angle = (
            single_support_zmp(PARAMS, gamma0 + e, z, z, exact=True)
            - single_support_zmp(PARAMS, gamma0 - e, z, z, exact=True)
        ) / (2 * h)
        assert d_angle == pytest.approx(c.alpha_1[i], rel=1e-6)
        d_acc = (
            single_support_zmp(PARAMS, gamma0, z, e, exact=True)
            - single_support_zmp(PARAMS, gamma0, z, -e, exact=True)
        ) / (2 * h)
        assert d_acc == pytest.approx(-c.alpha_3[i], rel=1e-6)
    # The speed term is a quadratic form: probe it with unit speeds along pairs of motors.
    for i in range(3):
        for k in range(3):
            v = np.zeros(3)
            v[i] += 1.0
            v[k] += 1.0
            first_order = single_support_zmp(PARAMS, gamma0, v * 1e-2, z) - single_support_zmp(
                PARAMS, gamma0, z, z
            )
            assert first_order == pytest.approx(-(v @ c.alpha_2 @ v) * 1e-4, rel=1e-9)


def test_the_system_outputs_eq2_and_converts_to_autodiff():
    system = SingleSupportReducedZmp(PARAMS)
    context = system.CreateDefaultContext()
    gamma, speed, acc = [60.0, 290.0, 250.0], [5.0, -3.0, 2.0], [100.0, -50.0, 20.0]
    for port, value in (
        ("motor_angles", gamma),
        ("motor_speeds", speed),
        ("motor_accelerations", acc),
    ):
        system.GetInputPort(port).FixValue(context, value)
    assert system.get_output_port().Eval(context)[0] == pytest.approx(
        single_support_zmp(PARAMS, gamma, speed, acc)
    )
    ad = system.ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    for port, value in (
        ("motor_angles", gamma),
        ("motor_speeds", speed),
        ("motor_accelerations", acc),
    ):
        ad.GetInputPort(port).FixValue(ctx, [AutoDiffXd(v) for v in value])
    assert ad.get_output_port().Eval(ctx)[0].value() == pytest.approx(
        single_support_zmp(PARAMS, gamma, speed, acc)
    )


def test_an_operating_point_off_the_travel_is_refused():
    with pytest.raises(ValueError, match="gamma = "):
        single_support_eq2(PARAMS, (50.0, 5000.0, 270.0))
    with pytest.raises(ValueError, match="motor_angles_rad"):
        single_support_eq2(PARAMS, (50.0, 270.0))
