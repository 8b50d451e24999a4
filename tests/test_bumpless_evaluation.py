"""E6.bumpless's evaluation: every switch of a scheduled run against its counterfactual (the
outgoing regulator kept on), for the observability transfer and the two without it, on E6
and on a three-region run (Caballero et al. 2004, sec. 10, Fig. 27)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from biped_zmp.experiments.bumpless import compare_transfers, evaluate_bumpless
from biped_zmp.experiments.scenarios import load_scenario, scenario_to_config
from biped_zmp.simulation.cascade import outer_loop_controller


@pytest.fixture(scope="module")
def e6():
    case = load_scenario("e6_switching").case("scheduled")
    config = scenario_to_config(case)
    return compare_transfers(config, case.duration_s), config


def test_every_switch_is_judged_and_only_the_transfer_passes(e6):
    evaluations, _ = e6
    by = {ev.transfer: ev for ev in evaluations}
    assert set(by) == {"observability", "conditioning", "none"}
    for ev in evaluations:
        assert ev.completed and len(ev.switches) == 2  # E -> C under the load, C -> E after
        assert [(s.from_region, s.to_region) for s in ev.switches] == [(1, 0), (0, 1)]
    assert by["observability"].passed
    assert not by["conditioning"].passed and not by["none"].passed
    for s in by["observability"].switches:
        print(
            f"observability {s.from_region}->{s.to_region} at {s.time_s:.4f} s: largest speed "
            f"increment before {s.increment_before:.3f}, after {s.increment_after:.3f}, "
            f"counterfactual {s.counterfactual_increment_after:.3f} motor rad/s"
        )


def test_the_step_allowance_is_what_the_ramp_prediction_misses(e6):
    """The step of s - s_cf may exceed the set point's own largest increment by |D_in - D_out|
    x the error's largest second difference (the slope transfer's miss), not by |D_in -
    D_out| x its largest increment (a held-error transfer's miss): at E6's switches the
    second difference is under a tenth of the increment."""
    evaluations, config = e6
    obs = next(ev for ev in evaluations if ev.transfer == "observability")
    d_c, d_e = (
        r.D for r in outer_loop_controller(config, config.initial_trunk_motor_rad).regulators
    )
    for s in obs.switches:
        assert 0 < s.error_second_difference < 0.1 * s.error_increment
        np.testing.assert_allclose(
            s.feedthrough_step, abs(d_e - d_c) * s.error_second_difference, rtol=1e-12
        )
        own = max(s.increment_before, s.counterfactual_increment_after, 0.01)
        np.testing.assert_allclose(s.step_bound, own + s.feedthrough_step, rtol=1e-12)


def test_a_switch_at_the_speed_limit_compares_nothing_and_is_not_judged(e6):
    """E6's E -> C switch comes with the speed set point at its limit in both runs: every
    compared value is exactly 0, so it is not judged; the C -> E switch is, and passes."""
    evaluations, _ = e6
    obs = next(ev for ev in evaluations if ev.transfer == "observability")
    silent, judged = obs.switches
    assert silent.at_speed_limit and not silent.compared
    assert silent.increment_after == silent.speed_deviation == silent.zmp_deviation == 0.0
    assert judged.compared and judged.passed
    assert obs.judged == (judged,) and obs.passed


def test_the_kick_without_the_transfer_is_the_one_reported(e6):
    """Tracking mode alone: at the C -> E switch the speed set point steps by several motor
    rad/s in one sample, against a few tenths before it and in the counterfactual."""
    evaluations, _ = e6
    cond = next(ev for ev in evaluations if ev.transfer == "conditioning")
    c_to_e = cond.switches[1]
    assert c_to_e.increment_after > 10 * max(
        c_to_e.increment_before, c_to_e.counterfactual_increment_after
    )
    assert not (c_to_e.increment_ok or c_to_e.step_ok or c_to_e.speed_ok)
    obs = next(ev for ev in evaluations if ev.transfer == "observability").switches[1]
    assert obs.increment_after < 0.1 * c_to_e.increment_after
    assert obs.speed_deviation < 0.1 * c_to_e.speed_deviation


def test_the_counterfactual_shares_the_history_and_departs_after(e6):
    evaluations, _ = e6
    for s in next(ev for ev in evaluations if ev.transfer == "conditioning").switches:
        tr = s.trace
        before = tr.t < s.time_s
        assert (tr.speed[before] == tr.speed_counterfactual[before]).all()
        assert abs(tr.speed - tr.speed_counterfactual).max() > 1.0


def test_the_log_must_be_at_the_controller_sample(e6):
    _, config = e6
    with pytest.raises(ValueError, match="log_period_s.*controller's sample"):
        evaluate_bumpless(dataclasses.replace(config, log_period_s=0.005), 1.0)
    with pytest.raises(ValueError, match="transfer"):
        evaluate_bumpless(config, 1.0, transfer="smooth")
