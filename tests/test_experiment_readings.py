"""The readings the experiments' claims are evaluated under (Caballero et al. 2004, secs. 8-10):
each is checked against the number it is chosen from, not against a claim's verdict."""

import dataclasses
import math

import numpy as np
import pytest

from biped_zmp.design import hinf
from biped_zmp.design.chain import paper_regulator
from biped_zmp.experiments.authority import trunk_authority
from biped_zmp.experiments.claim_bounds import feasibility_bound
from biped_zmp.experiments.claims import loop_numbers, uncertainty_bound_at
from biped_zmp.experiments.scenarios import (
    compensating_k_ff_sign,
    load_scenario,
    scale_amplitudes,
)
from biped_zmp.model.calibrations import (
    CALIBRATIONS,
    SENSITIVITY_CALIBRATIONS,
    calibrated_prototype,
    calibration_gain_factor,
)
from biped_zmp.model.statics import static_zmp_sensitivities
from biped_zmp.paper import equations as paper
from biped_zmp.paper.estimated_model import EstimatedMotorModel


def test_e3_frequency_is_where_the_sensitivity_crosses_one():
    """E3's one-sided case runs where |S| of eq. 9 with eq. 16 is 1: the loop can move the
    mean only (the scenario file's 0.168 Hz is that crossing, rounded)."""
    case = load_scenario("e3_platform_sinusoid").case("one_sided")
    f = case.disturbances.platform_sinusoids[0].frequency_hz
    S, _, _ = hinf.closed_loop_maps(paper.plant_gp(), paper_regulator("eq16"))
    assert abs(S(2j * math.pi * f)) == pytest.approx(1.0, abs=0.01)
    assert loop_numbers().s_above_one_from_rad_per_s == pytest.approx(2 * math.pi * f, rel=0.01)


def test_one_sided_profile_has_its_mean_equal_to_its_amplitude():
    """After the fade-in the tilt swings between 0 and 2A: mean A, amplitude A."""
    from biped_zmp.experiments.scenarios import scenario_to_config

    case = load_scenario("e3_platform_sinusoid").case("one_sided")
    cfg = scenario_to_config(case)
    t = np.linspace(case.metrics.analysis_start_s, case.metrics.analysis_end_s, 20001)
    tilt = np.array([sum(p(x)[0] for p in cfg.platform_profiles) for x in t])
    a = case.disturbances.platform_steps[0].amplitude_rad
    assert tilt.mean() == pytest.approx(a, rel=1e-3)
    assert 0.5 * (tilt.max() - tilt.min()) == pytest.approx(a, rel=1e-3)
    assert tilt.min() == pytest.approx(0.0, abs=1e-6 * a)


def test_compensating_k_ff_sign_comes_from_the_estimate():
    """The sign follows the printed Delta_hat: flip the trunk row's sign and it flips."""
    assert compensating_k_ff_sign() == -1.0
    flipped = EstimatedMotorModel(gravity_jacobian=((0.167, 0.167), (0.0, -0.5)))
    from biped_zmp.model.calibrations import printed_static_gain_ratio

    assert printed_static_gain_ratio(flipped) < 0
    # The model agrees: both motors move its static ZMP the same way in both calibrations.
    for name in CALIBRATIONS:
        s = static_zmp_sensitivities(calibrated_prototype(name))
        assert math.copysign(1.0, s["compensating_k_ff"]) == compensating_k_ff_sign()
    e5 = load_scenario("e5_ankle_sinusoid")
    assert e5.case("ff").effective_k_ff == -1.25 and e5.case("ff_literal").effective_k_ff == 1.25


def test_static_reach_is_below_the_linear_estimate_and_inside_the_bounds():
    """The SMART gain falls toward the stops, so the exact reach is below G_P(0) x travel;
    eq. 10's set at most multiplies eq. 9's bound by 1 + |W_G(0)| = 1.600."""
    # A sensitivity calibration has k times eq. 9's gain: it is not a plant of eq. 10's set.
    for name in (n for n in CALIBRATIONS if n not in SENSITIVITY_CALIBRATIONS):
        a = trunk_authority(name)
        for side in ("toward_heel", "toward_toes"):
            assert a.static_reach_by_side[side] < a.linear_estimate_by_side[side]
            assert a.uncertainty_bound_by_side[side] == pytest.approx(
                (1 + 1441 / 2401) * a.eq9_bound_by_side[side], rel=1e-9
            )
            # The true prototype is a plant inside eq. 10's set: its reach respects the bound.
            assert a.static_reach_by_side[side] <= a.uncertainty_bound_by_side[side]
        assert a.static_reach_zmp == min(a.static_reach_by_side.values())
        # The static bound of the dynamic helper is the static one.
        assert uncertainty_bound_at(a, -0.01) == pytest.approx(
            a.uncertainty_bound_by_side["toward_heel"]
        )


def test_each_calibrations_eq10_bound_is_its_own_plants():
    """The infeasible verdicts' bound is eq. 10's set around the calibration's own nominal
    plant: k x eq. 9's DC gain, k computed from its statics (1 for the calibrations to eq. 9,
    about 6.29 for realistic_body).  With eq. 9's reach shared by every calibration the
    realistic body's bound (0.045) would sit far below what its own trunk reaches (0.168)."""
    base = trunk_authority("printed_ratio")
    for name in CALIBRATIONS:
        a = trunk_authority(name)
        k = calibration_gain_factor(name)
        for side in ("toward_heel", "toward_toes"):
            assert a.eq9_bound_by_side[side] == pytest.approx(k * base.eq9_bound_by_side[side])
            # The calibration's prototype is a plant of its own eq. 10 set.
            assert a.static_reach_by_side[side] <= a.uncertainty_bound_by_side[side]
    body = trunk_authority("realistic_body")
    assert body.static_reach_zmp > 1.5 * min(base.uncertainty_bound_by_side.values())
    # The claims' bound (claim_bounds.feasibility_bound) reads the calibration's authority.
    needed = -0.1
    assert not feasibility_bound(body, needed).exceeded
    assert feasibility_bound(base, needed).exceeded
    assert feasibility_bound(body, needed).available == pytest.approx(
        calibration_gain_factor("realistic_body") * feasibility_bound(base, needed).available
    )
    assert body.gain_factor_k == calibration_gain_factor("realistic_body") > 6.0


def test_amplitude_scaling_scales_tilts_and_clips_the_ankle():
    e3 = load_scenario("e3_platform_sinusoid").case("one_sided")
    scaled, clipped = scale_amplitudes(e3, 2.0)
    assert not clipped and scaled.amplitude_rule is None
    assert scaled.disturbances.platform_steps[0].amplitude_rad == pytest.approx(0.1)
    assert scaled.disturbances.platform_sinusoids[0].amplitude_rad == pytest.approx(0.1)
    e5 = load_scenario("e5_ankle_sinusoid").case("no_ff")
    scaled, clipped = scale_amplitudes(e5, 100.0)
    assert clipped and scaled.disturbances.ankle_sinusoid.amplitude_motor_rad == 300.0
    dataclasses.replace(scaled, name="x").validate("x")  # still a valid case


def test_amplitude_scaling_scales_the_masses_only_when_asked():
    e4 = load_scenario("e4_combined").case("sinusoid_and_masses_in_reach")
    assert e4.amplitude_rule.scale_foot_loads
    kept, _ = scale_amplitudes(e4, 0.5)
    assert [ld.mass_kg for ld in kept.disturbances.foot_loads] == [1.0, 1.0]
    scaled, clipped = scale_amplitudes(e4, 0.5, scale_foot_loads=True)
    assert not clipped and [ld.mass_kg for ld in scaled.disturbances.foot_loads] == [0.5, 0.5]
    assert scaled.disturbances.platform_sinusoids[0].amplitude_rad == 0.025
    _, clipped = scale_amplitudes(e4, 50.0, scale_foot_loads=True)  # 50 kg > MAX_LOAD_MASS_KG
    assert clipped
