"""The E1-E6 claims' verdicts on fixed synthetic metrics whose verdicts are known by hand
(no simulation): each case sets the fields a claim reads to numbers chosen on either side of
the claim's criterion, so the expected verdict follows from the criterion's words alone."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from biped_zmp.experiments import claims_switching as CS
from biped_zmp.experiments import results as R
from biped_zmp.experiments.authority import trunk_authority
from biped_zmp.experiments.bumpless import (
    BumplessEvaluation,
    BumplessThresholds,
    SwitchJudgement,
    SwitchTrace,
)
from biped_zmp.experiments.catalog import NO_SWITCHING_LOOP
from biped_zmp.experiments.claims import CLAIMS
from biped_zmp.experiments.claims_periodic import claims_e3, claims_e4, claims_e5
from biped_zmp.experiments.claims_sliding import sliding_claim
from biped_zmp.experiments.runs import ClaimContext
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.paper.equations import SAMPLE_PERIOD_S

CAL = "printed_ratio"


@pytest.fixture(scope="module")
def ctx():
    return ClaimContext(CAL, trunk_authority(CAL), {})


def _loop(margin, mean=0.0, travel=0.0, inside=1.0, events=()):
    return R.LoopMetrics(
        margin=margin,
        mean_deviation=mean,
        amplitude=margin,
        limits=R.LimitsHit(travel_fraction=travel),
        sliding=R.SlidingMetrics(
            s_a=(1.0, 1.0),
            ankle=R.SlidingStats(fraction_outside=1.0 - inside),
            trunk=R.SlidingStats(fraction_outside=1.0 - inside),
        ),
        events=tuple(events),
    )


def _case(closed, opened=None, rule=None):
    loops = {"closed": closed} | ({"open": opened} if opened is not None else {})
    return R.CaseMetrics(loops=loops, amplitude_rule=rule)


def _rule(target, achieved, setting=1.0, relative_to="static_reach"):
    return R.AmplitudeRule(
        probe_amplitude=0.05,
        measure="open_margin",
        target_setting=setting,
        relative_to=relative_to,
        target=target,
        probe_value=target,
        factor=1.0,
        achieved=achieved,
    )


def _by_id(claims):
    return {c.id: c for c in claims}


# ------------------------------------------------------------------------------------------
# E6.bumpless: a switch that compares nothing is untested.
# ------------------------------------------------------------------------------------------
def _switch(time_s, increment, deviation, passed=True):
    z = np.zeros(3)
    return SwitchJudgement(
        time_s=time_s,
        from_region=0,
        to_region=1,
        speed_at_switch=0.0,
        at_speed_limit=increment == 0.0,
        increment_before=increment,
        increment_after=increment,
        counterfactual_increment_after=increment,
        difference_step=increment,
        difference_step_after_s=0.0,
        feedthrough_ratio=1.0,
        feedthrough_step=0.0,
        step_bound=2 * increment,
        error_increment=0.0,
        error_second_difference=0.0,
        speed_deviation=deviation,
        speed_tracking_rms=1.0,
        position_deviation=deviation,
        position_tracking_max=1.0,
        zmp_deviation=0.0,
        increment_ok=passed,
        step_ok=True,
        speed_ok=True,
        position_ok=True,
        zmp_ok=True,
        trace=SwitchTrace(z, z, z, z, z, z, z),
    )


def _bumpless(monkeypatch, switches):
    ev = BumplessEvaluation("observability", "kernel", 1.0, True, BumplessThresholds(), switches)
    monkeypatch.setattr(CS, "scenario_case_config", lambda case, cal: None)
    monkeypatch.setattr(CS, "evaluate_bumpless", lambda *a, **k: ev)
    case = SimpleNamespace(name="scheduled", duration_s=1.0)
    return CS._bumpless_claim(case, SimpleNamespace(calibration=CAL), True)


def test_e6_bumpless_rests_on_the_judged_switches(monkeypatch):
    """One switch with every compared value exactly 0 (both runs at the speed limit) and one
    that passes: judged 1, untested 1, pass; the untested row has ok None."""
    c = _bumpless(monkeypatch, (_switch(1.79, 0.0, 0.0), _switch(6.34, 0.25, 0.3)))
    assert c.verdict == "pass"
    assert c.value("switches judged").value == 1 and c.value("untested").value == 1
    assert c.value("passed").value == 1
    assert [e.ok for e in c.evidence] == [None, True]
    assert c.evidence[0].why.startswith("untested: every compared value is exactly 0")


def test_e6_bumpless_with_only_silent_switches_is_untested(monkeypatch):
    c = _bumpless(monkeypatch, (_switch(1.79, 0.0, 0.0),))
    assert c.verdict == "untested"
    assert c.reason.startswith("untested: every one of the 1 switches")


def test_e6_bumpless_fails_on_a_judged_switch_that_fails(monkeypatch):
    c = _bumpless(monkeypatch, (_switch(1.79, 0.0, 0.0), _switch(6.34, 0.25, 0.3, passed=False)))
    assert c.verdict == "fail"
    assert [e.ok for e in c.evidence] == [None, False]


# ------------------------------------------------------------------------------------------
# E4: the rescaled bound scales with the disturbance; a rule that misses is untested.
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def e4():
    return load_scenario("e4_combined")


def _e4(e4, ctx, main, in_reach):
    metrics = {"sinusoid_and_masses": main, "sinusoid_and_masses_in_reach": in_reach}
    return _by_id(claims_e4(e4, metrics, None, ctx))


def test_e4_in_reach_needs_half_the_open_loop_margin(e4, ctx):
    """Rescaled, closed <= (0.1 / 0.2) x open: 0.040 against an open 0.048 (0.83) fails,
    though it is below 0.1 and below the open loop; 0.020 (0.42) passes.  The rules are set
    on target (miss 0), the main case at the paper's 0.2 with 0.09 <= 0.1 passing."""
    reach = ctx.authority.static_reach_zmp
    main = _case(_loop(0.09, -0.05), _loop(0.2, -0.07), _rule(0.2, 0.2, 0.2, "absolute"))
    for closed, verdict in ((0.040, "fail"), (0.020, "pass")):
        in_reach = _case(
            _loop(closed, -0.002, travel=0.134), _loop(0.048, -0.008), _rule(0.048, 0.048, 1.8)
        )
        c = _e4(e4, ctx, main, in_reach)
        assert c["E4.margin"].verdict == "pass"
        got = c["E4.margin_in_reach"]
        assert got.verdict == verdict, got.reason
        assert got.evidence[0].values[-1].text() == "trunk at its travel limit 13\u00a0%"
        assert "1.8 x the trunk's static reach" in got.rescaled, got.rescaled
    assert 0.048 / reach == pytest.approx(1.8, abs=0.05)  # the rescaled text's figure


def test_e4_in_reach_whose_rule_misses_its_target_is_untested(e4, ctx):
    """The rule wanted 0.0267 and its run gave 0.048 (+80 %): untested, and the rescaled text
    gives the achieved figure, not the target's."""
    reach = ctx.authority.static_reach_zmp
    main = _case(_loop(0.09, -0.05), _loop(0.2, -0.07), _rule(0.2, 0.2, 0.2, "absolute"))
    in_reach = _case(_loop(0.020, -0.002), _loop(0.048, -0.008), _rule(reach, 0.048))
    c = _e4(e4, ctx, main, in_reach)["E4.margin_in_reach"]
    assert c.verdict == "untested"
    assert "+80\u00a0% off its target 0.027" in c.reason, c.reason
    assert "0.048 = 1.8 x" in c.rescaled and "rule target 1 x" in c.rescaled
    # A rule 4 % off is within the 5 % tolerance: judged (0.020 <= 0.5 x 0.048 passes).
    near = _case(_loop(0.020, -0.002), _loop(0.048, -0.008), _rule(0.048 / 1.04, 0.048))
    assert _e4(e4, ctx, main, near)["E4.margin_in_reach"].verdict == "pass"
    # Scaling the masses with the platform, a miss is not the masses' static shift.
    both = dataclasses.replace(_rule(reach, 0.048), scaled_foot_loads=True)
    c = _e4(e4, ctx, main, _case(_loop(0.020, -0.002), _loop(0.048, -0.008), both))
    c = c["E4.margin_in_reach"]
    assert c.verdict == "untested" and "the platform and the masses together" in c.reason
    assert "static shifts" not in c.reason and "(scaled with the platform)" in c.rescaled


# ------------------------------------------------------------------------------------------
# E5: the title from the achieved margin, the factors against both baselines.
# ------------------------------------------------------------------------------------------
def test_e5_in_reach_text_and_factors_come_from_the_run(ctx):
    """no-FF 0.024, FF 0.006, open 0.018, literal 0.030: factor 4.0, 3.0 against the open
    loop, 1.3 no-FF against open, 0.80 with the literal sign; the rule's run gave 0.5 x the
    reach against its 0.65 x target: the title says 0.50."""
    e5 = load_scenario("e5_ankle_sinusoid")
    reach = ctx.authority.static_reach_zmp
    rule = _rule(0.65 * reach, 0.5 * reach, 0.65)
    paper_rule = _rule(0.1, 0.054, 0.1, "absolute")
    metrics = {
        "no_ff": _case(_loop(0.054), _loop(0.049), paper_rule),
        "ff": _case(_loop(0.027), rule=paper_rule),
        "ff_literal": _case(_loop(0.0635), rule=paper_rule),
        "no_ff_in_reach": _case(_loop(0.024), _loop(0.018), rule),
        "ff_in_reach": _case(_loop(0.006), rule=rule),
        "ff_literal_in_reach": _case(_loop(0.030), rule=rule),
    }
    c = _by_id(claims_e5(e5, metrics, None, ctx))["E5.feedforward_in_reach"]
    assert "0.50 x the trunk's static reach" in c.claim and "0.65 x the" not in c.claim
    assert "0.50 x" in c.rescaled and "rule target 0.65 x" in c.rescaled
    assert c.value("factor").number() == "4.0"
    assert c.value("factor against the open loop").number() == "3.0"
    assert c.value("without FF against the open loop").number() == "1.3"
    assert c.value("factor with the literal K_FF = +1.25").number() == "0.80"
    assert c.verdict == "pass"
    paper = _by_id(claims_e5(e5, metrics, None, ctx))["E5.feedforward"]
    assert paper.value("factor with the literal K_FF = +1.25").number() == "0.85"


# ------------------------------------------------------------------------------------------
# Printed margins: two significant digits, so a row's numbers give its verdict.
# ------------------------------------------------------------------------------------------
def test_margins_print_to_two_significant_digits():
    assert R.zmp_value("", 0.0166).number() == "0.017"
    assert R.zmp_value("", 0.0233).number() == "0.023"
    assert R.zmp_value("", 0.0047).number() == "0.0047"
    assert R.zmp_value("", 0.0233, digits=1).number() == "0.02"


def test_e3_in_reach_row_prints_numbers_that_give_its_verdict(ctx):
    """open 0.0267, closed 0.0166: ratio 0.622, inside 0.25-0.75 (pass); the printed 0.017 /
    0.027 = 0.63 is inside too, and the ratio prints 0.6 (one decimal: its roundoff ensemble
    reaches the two-decimal edge 0.625)."""
    e3 = load_scenario("e3_platform_sinusoid")
    metrics = {
        "one_sided": _case(_loop(0.176, -0.073), _loop(0.2046, -0.099)),
        "one_sided_in_reach": _case(_loop(0.0166, 3e-5), _loop(0.0267, -0.013)),
        "level_mean": _case(_loop(0.238), _loop(0.1996)),
    }
    c = _by_id(claims_e3(e3, metrics, None, ctx))["E3.margin_in_reach"]
    assert c.verdict == "pass"
    printed = [float(v.number()) for v in c.values]
    assert printed == [0.027, 0.017, 0.6]
    assert 0.25 <= printed[1] / printed[0] <= 0.75
    assert _by_id(claims_e3(e3, metrics, None, ctx))["E3.margin"].verdict in ("fail", "infeasible")


@pytest.mark.parametrize(
    "closed, verdict",
    [(0.0499, "fail"), (0.0501, "pass"), (0.1499, "pass"), (0.1501, "infeasible")],
)
def test_e3_band_is_the_papers_0_1_to_its_printed_digit(ctx, closed, verdict):
    """The paper prints 0.2 -> 0.1 to one significant digit: a closed-loop margin against an
    open loop of 0.2 passes from 0.05 to 0.15 (what prints 0.1), ratio 0.25-0.75.  Above it
    the needed static correction 0.25 x 0.2 = 0.05 exceeds eq. 10's most (0.0457 toward the
    toes): infeasible; below it the loop over-corrects: fail."""
    e3 = load_scenario("e3_platform_sinusoid")
    metrics = {"one_sided": _case(_loop(closed, -0.05), _loop(0.2, -0.1))}
    c = claims_e3(e3.subset(["one_sided"]), metrics, None, ctx)[0]
    assert c.verdict == verdict, c.reason
    assert "0.25-0.75" in c.claim and "one significant digit" in c.reading


def test_a_bound_prints_its_sides_apart_in_the_inequalitys_direction():
    """0.95 x 0.0512 = 0.0486 needed against 0.0457: one digit would print 0.04 against
    0.05, the wrong way round; two digits print 0.048 against 0.046."""
    b = R.Bound("ZMP correction", 0.0512, 0.0457)
    assert b.text() == "ZMP correction: needs more than 0.048, at most 0.046 available"
    assert R.Bound("q", 0.07, 0.0454).text() == "q: needs more than 0.06, at most 0.05 available"
    assert R.Bound("q", 0.02, 0.0457).text() == "q: needs at most 0.02, more than 0.04 available"


# ------------------------------------------------------------------------------------------
# E1: the cases outside the reach are rows, counted, infeasible; the peak's excess.
# ------------------------------------------------------------------------------------------
def _e1_event(kind, settling, peak):
    return R.EventMetrics(
        time_s=1.0, kind=kind, band=0.002, settling_time_s=settling, peak_excursion=peak,
        peak_time_s=1.3,
    )  # fmt: skip


def test_e1_settling_counts_the_cases_outside_the_reach_as_infeasible_rows(ctx):
    """m05_front (shift 0.015, inside the reach 0.027) settles in 1.5 s and 2.5 s: judged,
    pass; m2_front (shift 0.057, outside) never settles: two rows, ok None, infeasible, not
    in the verdict.  Counts: 2 of 4 settled, 2 judged, 2 infeasible.  Peaks: closed 0.0216
    against open 0.0200 is 8 % above (prints 10 % to the nearest 5 %)."""
    sset = load_scenario("e1_load_steps").subset(["m05_front", "m2_front"])

    def case(t_place, t_remove, closed_peak):
        closed = [
            _e1_event("load_placed", t_place, closed_peak),
            _e1_event("load_removed", t_remove, 0.01),
        ]
        opened = [_e1_event("load_placed", None, 0.02), _e1_event("load_removed", None, 0.02)]
        return _case(_loop(0.02, events=closed), _loop(0.02, events=opened))

    metrics = {"m05_front": case(1.5, 2.5, 0.0216), "m2_front": case(None, None, 0.01)}
    runs = _sliding_runs(sset, _phi_with_exits([]), _phi_with_exits([]), rail_fraction=0.0)
    claims = _by_id(CLAIMS["E1"](sset, metrics, runs, ctx))
    c = claims["E1.settling"]
    assert c.verdict == "pass", c.reason
    assert [e.ok for e in c.evidence] == [True, True, None, None]
    assert all(e.why.startswith("infeasible: static shift +0.05") for e in c.evidence[2:])
    assert c.summary.startswith(
        "events settled within 1-3 s 2 of 4; judged (inside the reach) 2; infeasible (outside it) 2"
    ), c.summary
    peak = claims["E1.peak"]
    assert peak.verdict == "fail" and peak.value("by up to").number() == "10\u00a0%"
    # One judged event outside 1-3 s fails the claim.
    metrics["m05_front"] = case(3.2, 2.5, 0.0216)
    assert CLAIMS["E1"](sset, metrics, runs, ctx)[0].verdict == "fail"


# ------------------------------------------------------------------------------------------
# E1.sliding: the law against its k_s = 0 counterfactual, per event window and joint.
# ------------------------------------------------------------------------------------------
_T = np.arange(0.0, 9.0, SAMPLE_PERIOD_S)  # a 9 s E1 run sampled at the controller's 0.9 ms
_WINDOWS = ((1.0, 5.0), (5.0, 9.0))  # mass placed at 1 s, removed at 5 s


def _phi_with_exits(lengths, start_s=2.0, gap_samples=50):
    """Sliding variables [motor rad/s] inside the 20 rad/s band but for runs of ``lengths``
    samples at 30 rad/s (in each window, from ``start_s`` after its start, ``gap_samples``
    apart), both joints alike."""
    phi = np.full(_T.size, 5.0)
    for w0, _ in _WINDOWS:
        k = int(np.searchsorted(_T, w0 + start_s))
        for n in lengths:
            phi[k : k + n] = 30.0
            k += n + gap_samples
    return np.vstack([phi, phi])


class _Log:
    def __init__(self, phi, volts):
        self.t = _T
        self._signals = {"sliding_variables": phi, "motor_voltage_V": volts}

    def __getitem__(self, name):
        return self._signals[name]


def _sliding_runs(sset, phi_law, phi_cf, rail_fraction):
    """Runs of every case of ``sset``: the law's and the k_s = 0 counterfactual's sliding
    variables, the amplifier at its 12 V rail on the first ``rail_fraction`` of each
    window's samples."""
    volts = np.zeros((2, _T.size))
    for w0, w1 in _WINDOWS:
        k0, k1 = np.searchsorted(_T, (w0, w1))
        volts[:, k0 : k0 + int(rail_fraction * (k1 - k0))] = 12.0
    runs = {}
    for c in sset.cases:
        runs[(c.name, "closed")] = SimpleNamespace(log=_Log(phi_law, volts))
        runs[(c.name, NO_SWITCHING_LOOP)] = SimpleNamespace(log=_Log(phi_cf, volts))
    return runs


def _sliding(phi_law, phi_cf, rail_fraction=0.0):
    sset = load_scenario("e1_load_steps").subset(["m2_front"])
    events = [
        R.EventMetrics(time_s=w0, kind=k, window_s=(w0, w1))
        for (w0, w1), k in zip(_WINDOWS, ("load_placed", "load_removed"))
    ]
    metrics = {"m2_front": _case(_loop(0.02, events=events))}
    runs = _sliding_runs(sset, phi_law, phi_cf, rail_fraction)
    return sliding_claim(sset, metrics, runs, 12.0)


def test_e1_sliding_passes_where_the_law_keeps_more_inside_than_k_s_0():
    """Law: never outside; k_s = 0: 400 of the window's 4445 samples outside (9 points
    less inside, far above roundoff's 1 point): every window and joint attracts, pass."""
    c = _sliding(_phi_with_exits([]), _phi_with_exits([100] * 4))
    assert [e.status for e in c.evidence] == ["meets"] * 4
    assert c.verdict == "pass" and c.value("event windows judged").value == 4


def test_e1_sliding_fails_where_the_counterfactual_holds_the_band_as_well():
    """The same sliding variables with and without the switching term: no gain, fail."""
    phi = _phi_with_exits([3, 5])
    c = _sliding(phi, phi)
    assert c.verdict == "fail" and {e.status for e in c.evidence} == {"misses"}
    assert "within roundoff's 1.0 points / 2 samples" in c.evidence[0].why


def test_e1_sliding_counts_a_return_three_samples_sooner_and_not_two():
    """Equal fractions inside (4 samples outside each): the law's longest exit of 1 sample
    against k_s = 0's 4 is three samples sooner (meets); 2 against 4 is two, roundoff's
    spread (misses)."""
    assert _sliding(_phi_with_exits([1, 1, 1, 1]), _phi_with_exits([4])).verdict == "pass"
    assert _sliding(_phi_with_exits([2, 2]), _phi_with_exits([4])).verdict == "fail"


def test_e1_sliding_is_untested_where_the_amplifier_sits_at_its_rail():
    """At the rail on 60 % of each window's samples (more than half): every row untested,
    the verdict untested, though the law would pass against k_s = 0; at 40 % judged."""
    law, cf = _phi_with_exits([]), _phi_with_exits([100] * 4)
    c = _sliding(law, cf, rail_fraction=0.6)
    assert {e.status for e in c.evidence} == {"untested"} and c.verdict == "untested"
    assert c.reason.startswith("untested: on every event window the amplifier is at its 12 V")
    assert c.reason.endswith("(judged anyway against k_s = 0 it would pass)")
    assert _sliding(law, cf, rail_fraction=0.4).verdict == "pass"


def test_a_claim_with_an_untested_row_keeps_it_out_of_the_reason():
    row = R.Evidence("c", "x", (R.Value("v", 0.0),), None, "untested: nothing compared")
    claim = R.Claim("X.y", "c", '"w"', "p", "r", (R.Value("v", 1),), (row,), "pass")
    assert claim.failing == () and claim.reason == ""
    assert dataclasses.replace(claim, verdict="untested", fail_text="why").reason == (
        "untested: why"
    )


def test_e2_settling_passes_inside_2_to_6_s_only(ctx):
    """The tilt step settling in 2.8 s passes; 1.5 s and 6.5 s fail with the comparison; a
    step the trunk can hold (open-loop step 0.026, inside the reach) is never infeasible."""
    e2 = load_scenario("e2_platform_step")

    def metrics(ts):
        ev = R.EventMetrics(
            time_s=1.0, kind="platform_step", band=0.0026, open_loop_step=-0.026,
            settling_time_s=ts, peak_excursion=0.17, window_s=(1.0, 9.0),
        )  # fmt: skip
        fixed = R.EventMetrics(kind="platform_step", band=0.0026, settling_time_s=2.0)
        return {
            "tilt_step": _case(_loop(0.17, events=(ev,)), _loop(0.2, events=(ev,))),
            "fixed_tilt": _case(_loop(0.17, events=(fixed,))),
        }

    for ts, verdict, why in (
        (2.8, "pass", ""),
        (1.5, "fail", "1.5 s < 2 s"),
        (6.5, "fail", "6.5 s > 6 s"),
    ):
        (c,) = CLAIMS["E2"](e2, metrics(ts), None, ctx)
        assert c.verdict == verdict and c.evidence[0].why.endswith(why), c.reason
