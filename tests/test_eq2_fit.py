"""Least-squares eq. 2 on logged runs."""

import numpy as np
import pytest

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.reduced_order_zmp import eq2_zmp, trunk_eq2_coefficients
from biped_zmp.sysid.eq2_fit import central_difference, eq2_prediction, fit_trunk_eq2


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
    zmp = np.array([eq2_zmp(params, (ankle, g), (0.0, s), (0.0, a))
                    for g, s, a in zip(gamma, speed, acc)])
    fit = fit_trunk_eq2(t, gamma, speed, zmp)
    # +-11 motor rad about the centre, where alpha_i(gamma) are nearly constant.
    centre = trunk_eq2_coefficients(params)
    for name in ("alpha_1", "alpha_3"):
        assert getattr(fit.coefficients, name) == pytest.approx(getattr(centre, name),
                                                                rel=2e-3), name
    assert fit.coefficients.zero_rad_s == pytest.approx(centre.zero_rad_s, rel=2e-3)
    assert fit.rms_residual < 0.02 * np.std(zmp)
    prediction = eq2_prediction(fit.coefficients, gamma, speed, acc)
    assert np.sqrt(np.mean((prediction - zmp) ** 2)) == pytest.approx(fit.rms_residual, rel=1e-6)


def test_central_difference_is_exact_on_a_parabola():
    t = np.sort(np.random.default_rng(1).uniform(0, 1, 50))
    np.testing.assert_allclose(central_difference(t, 3 * t ** 2)[1:-1], 6 * t[1:-1], rtol=1e-9)


@pytest.mark.parametrize("call, field", [
    (lambda t: fit_trunk_eq2(t, np.full_like(t, 270.0), np.zeros_like(t), np.zeros_like(t)),
     "trunk_motor_rad"),
    (lambda t: fit_trunk_eq2(t[::-1], t, t, t), "t = "),
    (lambda t: fit_trunk_eq2(t, t, t, t, skip_s=-1.0), "skip_s"),
])
def test_bad_runs_are_refused_with_the_field_named(call, field):
    with pytest.raises(ValueError, match=field):
        call(np.linspace(0, 1, 100))
