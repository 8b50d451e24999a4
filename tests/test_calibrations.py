"""The named calibrations of the prototype (Caballero et al. 2004, secs. 7.1 and 8)."""

import pytest

from biped_zmp.model.calibrations import (
    CALIBRATIONS,
    calibrated_prototype,
    leg_for_static_gain_ratio,
    printed_static_gain_ratio,
)
from biped_zmp.model.params import PrototypeParams, ankle_coefficient_leg
from biped_zmp.model.statics import static_zmp_sensitivities
from biped_zmp.paper import equations as paper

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


@pytest.mark.parametrize("name", list(CALIBRATIONS))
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
