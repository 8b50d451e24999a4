"""The named calibrations of the prototype (Caballero et al. 2004, secs. 7.1 and 8)."""

import control as ct
import numpy as np
import pytest

from biped_zmp.controllers.discrete_regulator import discretize_regulator
from biped_zmp.experiments.calibration_regulators import (
    regulators_for_calibration,
    scaled_regulator,
)
from biped_zmp.model.calibrations import (
    CALIBRATIONS,
    SENSITIVITY_CALIBRATIONS,
    calibrated_prototype,
    calibration_gain_factor,
    leg_for_static_gain_ratio,
    links_mass_height_per_total_mass_m,
    printed_static_gain_ratio,
)
from biped_zmp.model.params import PrototypeParams, ankle_coefficient_leg
from biped_zmp.model.statics import static_zmp_sensitivities
from biped_zmp.paper import equations as paper
from biped_zmp.simulation.cascade import CascadeConfig, default_regulator
from biped_zmp.sysid.linearize import linearize_prototype

# Eq. 9's DC gain per trunk motor rad: -144.1 / 1.185e6 (sec. 7.1).
EQ9_DC_GAIN = paper.G_P_NUM[-1] / paper.G_P_DEN[-1]


def test_printed_ratio_from_the_printed_numbers():
    # Delta_hat (sec. 8): (0.167 * 20.84 + 0.167 * 13.49) / (0.5 * 13.49) = 5.7331 / 6.745.
    assert printed_static_gain_ratio() == pytest.approx(5.73311 / 6.745, rel=1e-5)


def test_default_is_the_printed_ratio_leg_solved_again():
    """The hard-coded default leg is the root of the printed-ratio rule, re-solved here from
    the ankle-coefficient leg (same mass, length and inertia about the ankle)."""
    start = PrototypeParams(leg=ankle_coefficient_leg())
    solved = leg_for_static_gain_ratio(start, printed_static_gain_ratio())
    default = PrototypeParams().leg
    assert default.com_distance_m == pytest.approx(solved.com_distance_m, abs=2e-5)
    assert default.inertia_about_com_kg_m2 == pytest.approx(
        solved.inertia_about_com_kg_m2, abs=2e-5
    )
    assert calibrated_prototype("printed_ratio") == PrototypeParams()


@pytest.mark.parametrize("name, ratio", [("printed_ratio", 0.850), ("ankle_coefficient", 4.50)])
def test_static_gain_ratio_of_each_calibration(name, ratio):
    s = static_zmp_sensitivities(calibrated_prototype(name))
    assert s["ankle_over_trunk"] == pytest.approx(ratio, abs=0.01)
    # Both motors move the ZMP the same way, as Delta_hat's signs say.
    assert s["ankle_per_motor_rad"] * s["trunk_per_motor_rad"] > 0


@pytest.mark.parametrize("name", [n for n in CALIBRATIONS if n not in SENSITIVITY_CALIBRATIONS])
def test_both_keep_eq9s_dc_gain(name):
    """The trunk is the same in both: its static gain is eq. 9's within the ankle coupling
    (the compliant ankle yields a little under the trunk's reaction)."""
    s = static_zmp_sensitivities(calibrated_prototype(name))
    assert s["trunk_per_motor_rad"] == pytest.approx(EQ9_DC_GAIN, rel=0.01)


def test_ankle_coefficient_calibration_keeps_the_printed_coefficient():
    p = calibrated_prototype("ankle_coefficient")
    g = p.gravity_m_per_s2
    ankle = (p.leg.mass_kg * p.leg.com_distance_m + p.trunk.mass_kg * p.leg.length_m) * g
    assert ankle == pytest.approx(20.84, rel=2e-3)  # Delta_hat's 20.84 N m


def test_unknown_calibration_names_the_choices():
    with pytest.raises(ValueError, match="calibration.*printed_ratio"):
        calibrated_prototype("guess")


def test_the_price_of_eq9_and_the_printed_ratio():
    """Eq. 9's DC gain times Delta_hat's ratio is the ankle's static ZMP gain, -1.034e-4 per
    motor rad; per joint rad (SMART slope 1/1416 at the centre) and per kg of the robot it is
    sum(m h) above the ankle = 0.1465 (L/2) = 0.01465 m on a 0.2 m foot."""
    ankle_gain = printed_static_gain_ratio() * EQ9_DC_GAIN
    assert ankle_gain == pytest.approx(-1.0336e-4, rel=1e-3)
    p = calibrated_prototype("printed_ratio")
    s = static_zmp_sensitivities(p)
    assert s["ankle_per_motor_rad"] == pytest.approx(ankle_gain, rel=2e-3)
    per_kg = links_mass_height_per_total_mass_m(p)
    assert per_kg / (0.5 * p.foot.length_m) == pytest.approx(0.1465, rel=2e-3)
    # The ankle gravity coefficient (m1 lc1 + m2 l1) g is what is left after the trunk's own
    # m2 g lc2 (with its compliance): 2.59 N m of the 4.26 N m above the ankle.
    g = p.gravity_m_per_s2
    assert per_kg * p.total_mass_kg * g == pytest.approx(4.26, rel=5e-3)
    ankle = (p.leg.mass_kg * p.leg.com_distance_m + p.trunk.mass_kg * p.leg.length_m) * g
    assert ankle == pytest.approx(2.59, rel=5e-3)


def test_realistic_body_has_eq9s_zero_and_poles_and_k_times_its_gain():
    lin = linearize_prototype(params=calibrated_prototype("realistic_body"))
    g = lin.minimal_trunk_to_zmp()
    k = calibration_gain_factor("realistic_body")
    assert 5.0 < k < 8.0
    zeros = np.real(ct.zeros(g))
    zero = (-paper.G_P_NUM[-1] / paper.G_P_NUM[0]) ** 0.5  # 4.505 rad/s
    assert np.min(np.abs(zeros - zero)) < 2e-3 and np.min(np.abs(zeros + zero)) < 2e-3
    # Over the loop's band the response is k times eq. 9's (poles: the same sensor filter).
    w = np.logspace(-1, 0.5, 7)
    ratio = (
        ct.frequency_response(g, w).complex.ravel()
        / ct.frequency_response(paper.plant_gp(), w).complex.ravel()
    )
    assert np.max(np.abs(ratio / k - 1.0)) < 0.02
    # Half its mass or more well above the ankle: the upper body's centre of mass.
    p = calibrated_prototype("realistic_body")
    assert p.trunk.mass_kg >= 0.5 * p.total_mass_kg
    assert p.leg.length_m + p.trunk.com_distance_m >= 0.2
    assert links_mass_height_per_total_mass_m(p) > 10 * links_mass_height_per_total_mass_m()
    assert (
        calibration_gain_factor("printed_ratio")
        == calibration_gain_factor("ankle_coefficient")
        == 1.0
    )


def test_regulators_are_divided_by_k_under_the_sensitivity_calibration():
    config = regulators_for_calibration(CascadeConfig(), "realistic_body")
    k = calibration_gain_factor("realistic_body")
    eq16 = default_regulator()
    for w in (0.1, 1.0, 10.0):
        assert complex(config.regulator_centre(1j * w)) == pytest.approx(
            complex(eq16(1j * w)) / k, rel=1e-12
        )
    assert regulators_for_calibration(CascadeConfig(), "printed_ratio").regulator_centre is None
    reg = discretize_regulator(eq16, 0.9e-3)
    half = scaled_regulator(reg, 0.5)
    x = np.ones(reg.order)
    assert half.output(x, 0.3) == pytest.approx(0.5 * reg.output(x, 0.3), rel=1e-12)
