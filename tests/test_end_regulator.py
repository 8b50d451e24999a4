"""The end-region regulator C_red_E (Caballero et al. 2004, sec. 10): the centre design scaled
by the SMART gain ratio (same S and T at the end point) and the alternative synthesis with the
W_u roll-off ("another regulator, synthesized in similar way")."""

import dataclasses
import math

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_zmp.design import chain, hinf
from biped_zmp.design.robustness import loop_margins
from biped_zmp.model.params import PrototypeParams
from biped_zmp.paper import equations as pm

W = np.logspace(-3, 4, 1500)
OFFSET_MOTOR_RAD = 250.0


def _resp(sys, w=W):
    return np.asarray(ct.frequency_response(sys, w).complex).reshape(-1)


def _sensitivity(plant, controller):
    """S = 1/(1 - G C) for e = zmp - zmp_ref (docs/readings.md, (a))."""
    return 1.0 / (1.0 - _resp(plant) * _resp(controller))


def _centre(name):
    return (
        chain.paper_regulator("eq16")
        if name == "eq16"
        else chain.design_reduced_regulator().reduced_unscaled
    )


@pytest.fixture(scope="module")
def synthesized():
    return chain.end_regulator("eq16", OFFSET_MOTOR_RAD, "synthesis")


def test_ratio_and_signals():
    end = chain.end_regulator("eq16", OFFSET_MOTOR_RAD, "scaled_centre")
    centre = PrototypeParams().trunk_smart.motor_angle_centre_rad
    assert end.ratio == chain.smart_gain_ratio(centre + OFFSET_MOTOR_RAD)
    assert 0.0 < end.ratio < 1.0  # the SMART curve flattens away from the centre
    assert end.regulator.input_labels == ["zmp_error"]
    assert end.regulator.output_labels == ["trunk_motor_angle"]
    assert end.regulator.name == "C_red_E"
    assert end.method == "scaled_centre" and end.centre == "eq16" and end.design is None
    assert end.trunk_offset_motor_rad == OFFSET_MOTOR_RAD
    with pytest.raises(dataclasses.FrozenInstanceError):
        end.ratio = 1.0


def test_scaled_eq16_high_frequency_gain_within_10x_and_same_sign():
    """k of C ~ k/s (unscaled, motor rad/s per unit ZMP): eq. 16's divided by the ratio."""
    end = chain.end_regulator("eq16", OFFSET_MOTOR_RAD, "scaled_centre")
    eq16 = hinf.high_frequency_gain(chain.paper_regulator("eq16"))
    hf = end.high_frequency_gain
    assert hf.relative_degree == eq16.relative_degree == 1
    assert hf.sign == eq16.sign
    assert 0.1 < abs(hf.leading_coefficient / eq16.leading_coefficient) < 10.0
    assert hf.leading_coefficient == pytest.approx(eq16.leading_coefficient / end.ratio, rel=1e-9)


@pytest.mark.parametrize("centre", chain.END_CENTRES)
def test_scaled_centre_keeps_the_centre_loops_s_and_t(centre):
    """On ratio x eq. 9 the scaled-centre regulator gives the centre loop's S (and so T = 1 - S)
    exactly, and the same margins."""
    end = chain.end_regulator(centre, OFFSET_MOTOR_RAD, "scaled_centre")
    gp = pm.plant_gp()
    end_plant = ct.ss(gp) * end.ratio
    s_centre = _sensitivity(gp, _centre(centre))
    s_end = _sensitivity(end_plant, end.regulator)
    assert_allclose(s_end, s_centre, rtol=1e-9)
    # the state-space S of hinf (closed_loop_maps) agrees with the formula
    s_ss, _, _ = hinf.closed_loop_maps(end_plant, end.regulator)
    assert_allclose(_resp(s_ss), s_end, rtol=1e-6)
    m_end, m_centre = loop_margins(end.regulator, end_plant), loop_margins(_centre(centre))
    assert m_end["closed_loop_stable"] and m_centre["closed_loop_stable"]
    for key in ("gain_margin", "phase_margin_deg", "crossover_rad_s"):
        assert m_end[key] == pytest.approx(m_centre[key], rel=1e-6)


def test_synthesis_is_the_chain_on_the_ratio_scaled_plant(synthesized):
    d = synthesized.design
    plant = ct.ss(
        synthesized.ratio * pm.plant_gpe(),
        inputs=["trunk_motor_angle_scaled"],
        outputs=["zmp_scaled"],
    )
    again = chain.design_regulator(plant=plant)
    for m in "ABCD":
        assert np.array_equal(getattr(again.reduced_unscaled, m), getattr(d.reduced_unscaled, m))
    assert d.rolloff == chain.ROLLOFF and d.cost.stable
    assert_allclose(_resp(synthesized.regulator), _resp(d.reduced_unscaled), rtol=1e-12)
    m = loop_margins(synthesized.regulator, ct.ss(pm.plant_gp()) * synthesized.ratio)
    assert m["closed_loop_stable"]
    assert m["fastest_closed_loop_pole_rad_s"] < chain.NYQUIST_RAD_S / 5
    # a different loop from the centre's: S is not kept
    s_centre = _sensitivity(pm.plant_gp(), chain.paper_regulator("eq16"))
    s_synth = _sensitivity(ct.ss(pm.plant_gp()) * synthesized.ratio, synthesized.regulator)
    assert np.max(np.abs(s_synth / s_centre - 1.0)) > 0.05


def _positive_real_zeros(sys) -> int:
    z = np.atleast_1d(ct.zeros(sys))
    return int(np.sum((np.abs(z.imag) < 1e-9) & (z.real > 0)))


@pytest.mark.parametrize("name", ["eq16", "ours", "synthesis"])
def test_high_frequency_sign_follows_the_right_half_plane_zeros(name, synthesized):
    """On the positive real axis s C(s) is continuous (no pole there) and goes from its
    low-frequency sign (positive: docs/readings.md, (a)) to the sign of k, changing at each
    positive real zero. Eq. 16 has one (+13), so its k is negative; a regulator without one has
    a positive k, the opposite of eq. 16's."""
    c = {
        "eq16": chain.paper_regulator("eq16"),
        "ours": chain.design_reduced_regulator().reduced_unscaled,
        "synthesis": synthesized.regulator,
    }[name]
    low = 1e-5 * complex(np.ravel(c(1e-5))[0]).real
    assert low > 0
    flips = _positive_real_zeros(c) % 2
    assert hinf.high_frequency_gain(c).sign == (-1 if flips else 1)


def test_synthesis_high_frequency_gain_as_it_comes_out(synthesized):
    """Reported, not forced: magnitude against eq. 16's, and whether the sign matches
    (it does exactly when the synthesis has an odd number of positive real zeros)."""
    eq16 = hinf.high_frequency_gain(chain.paper_regulator("eq16"))
    hf = synthesized.high_frequency_gain
    assert hf.relative_degree == 1
    assert 0.1 < abs(hf.leading_coefficient / eq16.leading_coefficient) < 10.0
    same_sign = hf.sign == eq16.sign
    assert same_sign == (_positive_real_zeros(synthesized.regulator) % 2 == 1)


def test_design_end_regulator_is_the_synthesis(synthesized):
    ratio, design = chain.design_end_regulator(OFFSET_MOTOR_RAD)
    assert ratio == synthesized.ratio
    assert_allclose(_resp(design.reduced_unscaled), _resp(synthesized.regulator), rtol=1e-12)


@pytest.mark.parametrize(
    "args, match",
    [
        (("eq15", OFFSET_MOTOR_RAD, "scaled_centre"), "centre = 'eq15' is outside"),
        (("eq16", OFFSET_MOTOR_RAD, "rescaled"), "method = 'rescaled' is outside"),
        (("eq16", math.nan, "scaled_centre"), "trunk_offset_motor_rad = nan"),
        (("eq16", 1e4, "scaled_centre"), "motor"),
    ],
)
def test_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        chain.end_regulator(*args)
