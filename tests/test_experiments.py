"""The paper's experiments E1-E6 on the simulated prototype: claims asserted on the
closed-loop metrics.

Fast tests run one E1 case (0.5 kg at the front) and E2; the full claim set is
``@pytest.mark.slow`` (``make test-slow``).  Claims the model does not reproduce are
``xfail(strict=True)`` with the physical reason: they fail today, and if a model change made
them pass, the strict xfail would report it.

``BIPED_ZMP_EXPERIMENT_CACHE=DIR`` keeps the simulated runs between sessions (the cache is
keyed by the model's source, so a model change recomputes).
"""

import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from biped_zmp.experiments import metrics as M
from biped_zmp.experiments import results as R
from biped_zmp.experiments import runs as X
from biped_zmp.experiments.authority import trunk_authority
from biped_zmp.experiments.claims_periodic import (
    E3_RATIO_MAX,
    RULE_MISS_MAX,
    TRACKING_INSIDE_MIN,
)
from biped_zmp.experiments.claims_single_support import single_support_claims
from biped_zmp.experiments.results import zmp_value
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.statics import (
    centre_of_mass_height_m,
    static_tilt_shift,
    static_zmp_sensitivities,
)
from biped_zmp.pipeline.reduced_order import single_support_study
from biped_zmp.report.experiment_figures import plot_experiment
from biped_zmp.report.readme_claims import claims_markdown, readme_claims_block


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    env = os.environ.get("BIPED_ZMP_EXPERIMENT_CACHE")
    return env if env else str(tmp_path_factory.mktemp("experiment_cache"))


@pytest.fixture(scope="module")
def e1_case(cache_dir):
    sset = load_scenario("e1_load_steps").subset(["m05_front"])
    return X.run_experiment(sset, cache_dir)


@pytest.fixture(scope="module")
def e2(cache_dir):
    return X.run_experiment("e2_platform_step", cache_dir)


def _claim(result, cid):
    (c,) = [c for c in result.claims if c.id == cid]
    assert isinstance(c, R.Claim) and c.experiment == result.name
    assert c.verdict in R.VERDICTS
    assert '"' in c.paper_words or c.paper_words.startswith("not printed")  # the quoted words
    assert c.values and all(isinstance(v, R.Value) for v in c.values)
    assert (c.reason == "") == (c.verdict == "pass")
    return c


# --------------------------------------------------------------------------------------
# Fast: one E1 case, E2, caching, the metrics.json shape, figures.
# --------------------------------------------------------------------------------------


def test_e1_the_disturbance_is_the_static_load_shift(e1_case):
    """The open loop keeps the full static shift m x / (M + m) / (L/2) of the mass."""
    p = PrototypeParams()
    ld = e1_case.scenario_set.cases[0].disturbances.foot_loads[0]
    expected = ld.mass_kg * ld.position_m / (p.total_mass_kg + ld.mass_kg) / 0.1
    ev = e1_case.metrics["m05_front"].open.events
    assert ev[0].open_loop_step == pytest.approx(expected, rel=0.02)
    assert ev[1].open_loop_step == pytest.approx(-expected, rel=0.02)
    # The open loop never returns while the mass is on.
    assert ev[0].settling_time_s is None


def test_e1_closed_loop_settles_in_1_to_3_s_after_placing_and_removing(e1_case):
    closed = e1_case.metrics["m05_front"].closed
    for ev in closed.events:
        assert ev.settling_time_s is not None, ev
        assert 1.0 <= ev.settling_time_s <= 3.0, ev  # paper: about 2 s
        assert abs(ev.final_deviation) <= ev.band
    c = _claim(e1_case, "E1.settling")
    assert c.verdict == "pass"


@pytest.mark.xfail(
    strict=True,
    reason="right-half-plane zero of eq. 9 (+4.5 rad/s): the "
    "trunk's first motion pushes the ZMP the wrong way, closed-loop peak 2-4 % "
    "above the open loop",
)
def test_e1_closed_loop_peak_below_open_loop(e1_case):
    cm = e1_case.metrics["m05_front"].loops
    for evc, evo in zip(cm["closed"].events, cm["open"].events):
        assert evc.peak_excursion < evo.peak_excursion


def test_e1_sliding_band_statistics_are_reported(e1_case):
    sl = e1_case.metrics["m05_front"].closed.sliding
    for joint in ("ankle", "trunk"):
        assert 0.0 <= getattr(sl, joint).fraction_outside <= 1.0
        assert getattr(sl, joint).max_abs_phi > 0.0  # the inner loop chatters in its band
    _claim(e1_case, "E1.sliding")


def test_e2_open_loop_keeps_the_tilts_static_shift_and_the_verdict_follows(e2):
    """Tilted by alpha with its joints held, the robot's weight moves along the foot by
    h_com tan(alpha): the open-loop static shift is -h_com tan(alpha) / (L/2) (the trunk and
    leg lean a little further on their compliances: 10 %).  The rule sized the tilt for a
    static shift of 0.026 (the 1 kg rear mass's)."""
    p = PrototypeParams()
    for name in ("tilt_step", "fixed_tilt"):
        case = e2.scenario_set.case(name)
        alpha = case.disturbances.platform_steps[0].amplitude_rad
        shift = e2.metrics[name].open.events[0].open_loop_step
        assert shift == pytest.approx(static_tilt_shift(p, alpha), rel=0.10)
    # h_com by hand: (6.65 x 0.03 + 20 x (0.06 - 0.03481) + 3 x 0.43) / 29.65 = 0.0672 m.
    assert centre_of_mass_height_m(p) == pytest.approx(0.06723, rel=1e-3)
    rule_tilt = e2.scenario_set.case("tilt_step").disturbances.platform_steps[0].amplitude_rad
    # The rule scales the tilt linearly; tan(a)/a - 1 = a^2/3 = 5e-4 at 0.039 rad.
    assert abs(static_tilt_shift(p, rule_tilt)) == pytest.approx(0.026, rel=1e-3)
    _claim(e2, "E2.settling")  # its verdict on hand-known inputs: test_claims_verdicts.py


def test_reruns_reuse_the_cache_and_recompute_only_what_is_missing(cache_dir, e2, monkeypatch):
    calls = []
    real = X.simulate_run

    def counting(case, loop, *rest):
        calls.append((case.name, loop))
        return real(case, loop, *rest)

    monkeypatch.setattr(X, "simulate_run", counting)
    again = X.run_experiment("e2_platform_step", cache_dir)
    assert calls == []
    assert all(r.cached for r in again.runs.values())

    def physics(metrics):
        out = json.loads(json.dumps(R.to_json(metrics)))
        for case in out.values():
            for loop in case["loops"].values():
                loop.pop("cached")
        return out

    assert physics(again.metrics) == physics(e2.metrics)
    # Metadata travel with the logs.
    meta = again.runs[("tilt_step", "closed")].metadata
    assert meta["versions"]["numpy"] == np.__version__
    assert "PrototypeParams" in meta["config_repr"]
    assert meta["outer_loop_params"]["error_sign"] == -1


def test_run_keys_depend_on_the_physics_only():
    e1 = load_scenario("e1_load_steps")
    a, b = e1.case("m1_front"), e1.case("m1_rear")
    assert X.run_key(a, "closed") != X.run_key(b, "closed")
    assert X.run_key(a, "closed") != X.run_key(a, "open")
    renamed = dataclasses.replace(
        a,
        name="other",
        description="x",
        metrics=dataclasses.replace(a.metrics, settling_band_min=0.1),
    )
    assert X.run_key(renamed, "closed") == X.run_key(a, "closed")
    other_controller = dataclasses.replace(a, controller="ours", k_ff=0.0)
    assert X.run_key(other_controller, "closed") != X.run_key(a, "closed")
    assert X.run_key(other_controller, "open") == X.run_key(a, "open")
    assert X.run_key(a, "closed", "fingerprint1") != X.run_key(a, "closed", "fingerprint2")
    assert X.run_key(a, "closed", "f", "printed_ratio") != X.run_key(
        a, "closed", "f", "ankle_coefficient"
    )


def test_an_interrupted_job_keeps_what_was_finished(tmp_path, monkeypatch):
    """Deleting one cached run (as if the job had been killed during it) recomputes that
    run only."""
    sset = load_scenario("e1_load_steps").subset(["m05_front"])
    short = dataclasses.replace(
        sset, cases=[dataclasses.replace(sset.cases[0], duration_s=1.5, log_period_s=0.005)]
    )
    X.run_experiment(short, tmp_path)
    files = sorted((tmp_path / "runs").glob("*.npz"))
    assert len(files) == 3  # closed, open and the sliding counterpart
    open_key = X.run_key(short.cases[0], "open")
    (tmp_path / "runs" / f"{open_key}.npz").unlink()
    calls = []
    real = X.simulate_run
    monkeypatch.setattr(
        X,
        "simulate_run",
        lambda c, l, *rest: calls.append(l) or real(c, l, *rest),
    )
    X.run_experiment(short, tmp_path)
    assert calls == ["open"]
    assert not list((tmp_path / "runs").glob("*.tmp"))


def test_metrics_json_has_one_entry_per_experiment_with_claims(cache_dir, e2, tmp_path):
    data = X.run_all(cache_dir, names=("e2_platform_step",))
    path = X.write_metrics_json(data, tmp_path / "metrics.json")
    back = json.loads(path.read_text())
    assert list(back["experiments"]) == ["e2_platform_step"]
    (claim,) = back["claims"]
    assert claim["experiment"] == "e2_platform_step"
    assert {"paper_words", "reading", "values", "evidence", "verdict", "reason"} <= set(claim)
    assert back["schema_version"] == R.SCHEMA_VERSION
    assert R.claims_from_json([claim])[0].reason == claim["reason"]
    assert back["model_fingerprint"] == X.model_fingerprint()
    assert back["calibration"] == "printed_ratio"
    assert back["authority"]["static_reach_zmp"] == pytest.approx(0.0267, abs=5e-4)


def test_figures_are_written_as_png_and_svg(e1_case, e2, tmp_path):
    paths = plot_experiment(e1_case, tmp_path) + plot_experiment(e2, tmp_path)
    names = {p.name for p in paths}
    for stem in ("fig21_load_steps", "fig22_phase_portraits", "fig23_platform_step"):
        assert {f"{stem}.png", f"{stem}.svg"} <= names
    for p in paths:
        assert p.stat().st_size > 10_000


def test_a_user_file_runs_the_same_way(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(
        "name: my_push\nduration_s: 1.5\nopen_loop_counterpart: true\n"
        "disturbances:\n  foot_loads:\n"
        "    - {mass_kg: 0.7, position_m: -0.05, place_time_s: 0.5}\n"
    )
    result = X.run_experiment(path, tmp_path / "out")
    assert result.claims == []  # no claim set for a user's file
    cm = result.metrics["my_push"].loops
    assert set(cm) == {"closed", "open"}
    p = PrototypeParams()
    expected = 0.7 * -0.05 / (p.total_mass_kg + 0.7) / 0.1
    assert cm["open"].events[0].open_loop_step == pytest.approx(expected, rel=0.05)
    assert len(plot_experiment(result, tmp_path / "out")) == 2


# --------------------------------------------------------------------------------------
# Slow: the full claim set.
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def full(cache_dir):
    return {name: X.run_experiment(name, cache_dir, jobs=2) for name in X.EXPERIMENTS}


def _all_claims(full):
    return [c for r in full.values() for c in r.claims]


def _by_id(full):
    return {c.id: c for c in _all_claims(full)}


@pytest.mark.slow
def test_slow_claim_ids_are_the_stable_set(full):
    assert list(_by_id(full)) == [
        "E1.settling",
        "E1.peak",
        "E1.sliding",
        "E2.settling",
        "E3.margin",
        "E3.margin_in_reach",
        "E4.margin",
        "E4.margin_in_reach",
        "E5.feedforward",
        "E5.feedforward_in_reach",
        "E6.reliable",
        "E6.bumpless",
    ]
    for r in full.values():
        for c in r.claims:
            _claim(r, c.id)


@pytest.mark.slow
def test_slow_readme_claim_table_matches_these_claims(full_kernel):
    """The README's table is written from reproduce's metrics.json, whose claims run on the
    kernel (analysis/update_readme_claims.py); the slow run computes the same claims, so a
    stale README fails here.  The kernel against the diagram is the next test's job.  The
    sec. 4 claims follow the experiments' (reproduce's order), from the impulse study."""
    readme = Path(__file__).resolve().parents[1] / "README.md"
    single_support = single_support_claims(*single_support_study())
    metrics = {
        "claims": _all_claims(full_kernel) + single_support,
        "calibration": "printed_ratio",
    }
    assert readme_claims_block(readme) == claims_markdown(metrics)


@pytest.mark.slow
def test_slow_e1_settling_is_read_on_the_cases_inside_the_reach(full):
    """In-reach cases: the static shift m x / ((M + m) L/2) below the trunk's static reach on
    its side; the verdict is theirs alone, every event settling within 1-3 s."""
    c = _by_id(full)["E1.settling"]
    evaluated = [e.case for e in c.evidence if e.ok is not None]
    assert set(evaluated) == {
        "m05_front", "m05_rear", "m1_rear", "m05_front_cos03", "m05_front_cos15",
        "m1_rear_cos03", "m1_rear_cos15",
    }  # fmt: skip
    # The cases outside the reach are rows too, each event infeasible, not judged.
    outside = [e for e in c.evidence if e.ok is None]
    assert {e.case for e in outside} == {"m1_front", "m2_front", "m2_rear"}
    assert len(outside) == 6 and all(e.why.startswith("infeasible: ") for e in outside)
    assert c.value("of").value == 20
    for name in ("m1_front", "m2_front", "m2_rear"):
        assert f"{name}: static shift" in " ".join(c.notes)  # reported as authority findings


@pytest.mark.slow
def test_slow_e1_peak_claim_follows_the_metrics(full):
    c = _by_id(full)["E1.peak"]
    # The right-half-plane zero's inverse response puts closed-loop peaks above the open
    # loop's (the fast E1 test's strict xfail): the claim fails and says why.
    assert c.verdict == "fail"
    assert "right-half-plane zero" in c.notes[0] and "crosses over" in c.notes[0]


@pytest.mark.slow
def test_slow_e1_sliding_is_untested_at_the_rail(full):
    """Every E1 event window has the amplifier at its rail on most samples (the sampled
    loop with the printed gains chatters between the rails): E1.sliding is untested, with a
    counterfactual row per window and joint."""
    c = _claim(full["e1_load_steps"], "E1.sliding")
    n_windows = 2 * 2 * len(full["e1_load_steps"].scenario_set.cases)  # 2 events x 2 joints
    assert len(c.evidence) == n_windows
    assert c.verdict == "untested"
    assert {e.status for e in c.evidence} == {"untested"}


@pytest.mark.slow
def test_slow_e3_rules_reach_their_targets(full):
    """The amplitude rules: open-loop margin 0.2 (the paper's) and the static reach, reached
    within 5 % by the scaled runs (the ZMP is linear in the tilt while nothing saturates)."""
    r = full["e3_platform_sinusoid"]
    reach = trunk_authority("printed_ratio").static_reach_zmp
    for case, target in (("one_sided", 0.2), ("one_sided_in_reach", reach), ("level_mean", 0.2)):
        cm = r.metrics[case].loops
        assert cm["open"].margin == pytest.approx(target, rel=0.05)
    # One-sided: the open-loop mean about equals the amplitude.
    o = r.metrics["one_sided"].open
    assert abs(o.mean_deviation) == pytest.approx(o.amplitude, rel=0.1)


@pytest.mark.slow
def test_slow_e3_infeasible_exactly_when_the_needed_correction_exceeds_the_bound(full):
    """At the paper's open-loop 0.2 (|S| about 1 at 0.168 Hz) the ratio stays near 1, and
    the static correction the band's loosest end needs, 0.25 x 0.2 = 0.05, exceeds the most
    any plant inside eq. 10's set could make (0.0457 toward the toes): infeasible."""
    c = _by_id(full)["E3.margin"]
    o = full["e3_platform_sinusoid"].metrics["one_sided"].open
    bound = trunk_authority("printed_ratio").uncertainty_bound_by_side
    side = "toward_toes" if o.mean_deviation < 0 else "toward_heel"
    ratio = full["e3_platform_sinusoid"].metrics["one_sided"].closed.margin / o.margin
    assert ratio > E3_RATIO_MAX and (1 - E3_RATIO_MAX) * o.margin > bound[side]
    assert c.verdict == "infeasible"


@pytest.mark.slow
def test_slow_e5_compensating_sign_beats_the_literal_one(full):
    """With the sign from the estimate the feedforward helps; the literal +1.25 adds to the
    disturbance (both motors move the ZMP the same way)."""
    m = full["e5_ankle_sinusoid"].metrics
    no_ff = m["no_ff"].closed.margin
    assert m["ff"].closed.margin < no_ff < m["ff_literal"].closed.margin
    s = static_zmp_sensitivities()
    assert s["ankle_per_motor_rad"] < 0 and s["trunk_per_motor_rad"] < 0


@pytest.mark.slow
def test_slow_e6_switches_both_ways_and_the_position_set_point_is_continuous(full):
    c = full["e6_switching"].metrics["scheduled"].closed
    assert {e.to for e in c.switching} == {0, 1}
    for j in c.set_point_jumps.position:
        assert j.ratio <= 2.0  # the position set point integrates the speed
    assert all(e.settling_time_s is not None for e in c.events)
    assert c.time_outside_support_s == 0.0
    assert _by_id(full)["E6.reliable"].verdict == "pass"


def _check_claim_contract(c):
    """Numbers for every value; evidence rows unless the run never showed the claim's
    situation (``untested``); a reason for every verdict but pass, an untested one saying why."""
    assert all(v.value is not None or v.none_text for v in c.values), c
    assert c.evidence or c.verdict == "untested", c
    if c.verdict in ("fail", "infeasible", "untested"):
        assert c.reason, c
    if c.verdict == "untested":
        assert c.reason.startswith("untested: ") and c.fail_text, c


def test_e6_claims_on_a_run_with_no_switch_are_untested_with_the_reason(cache_dir):
    """Under ``realistic_body`` the trunk is stronger and the scenario's 1 kg load moves it
    only 250 -> about 193 motor rad from the centre, short of the 140 hand-over: a claim on
    switching judged on that run is neither met nor missed (the scenario is left as it is)."""
    r = X.run_experiment("e6_switching", cache_dir, calibration="realistic_body", backend="kernel")
    c = r.metrics["scheduled"].closed
    assert not c.switching
    for cid in ("E6.reliable", "E6.bumpless"):
        claim = _claim(r, cid)
        assert claim.verdict == "untested", claim
        assert claim.reason.startswith("untested: no switch on this run"), claim.reason
        assert "inward below 140, outward above 160" in claim.reason
    assert _claim(r, "E6.bumpless").evidence == ()
    for claim in r.claims:
        _check_claim_contract(claim)


def test_e6_reliable_on_a_run_with_no_switch_that_does_not_settle_fails(cache_dir):
    """``untested`` is for a run that did not show the situation; a failure the run did show
    stays a failure.  Under ``realistic_body`` (no switch) cut to 5.5 s, the removal at 5 s
    has 0.5 s to settle (it takes about 1.4 s): E6.reliable fails on that event and says
    the run never switched; E6.bumpless, with no switch to judge, stays ``untested``."""
    sset = load_scenario("e6_switching")
    cases = [
        dataclasses.replace(c, duration_s=5.5) if c.name == "scheduled" else c for c in sset.cases
    ]
    r = X.run_experiment(
        dataclasses.replace(sset, cases=cases),
        cache_dir,
        calibration="realistic_body",
        backend="kernel",
    )
    c = r.metrics["scheduled"].closed
    assert not c.switching
    assert any(ev.settling_time_s is None for ev in c.steps)
    reliable = _claim(r, "E6.reliable")
    assert reliable.verdict == "fail", reliable
    assert reliable.reason.startswith("fails: "), reliable.reason
    assert "not settled by 5.5 s" in reliable.reason
    assert "no switch on this run" in reliable.reason
    assert _claim(r, "E6.bumpless").verdict == "untested"


@pytest.mark.slow
def test_slow_every_claim_has_numbers_and_a_reason_when_it_fails(full):
    for r in full.values():
        for c in r.claims:
            _check_claim_contract(c)
            if c.verdict == "infeasible":
                assert c.bound is not None and c.bound.exceeded, c


def test_kernel_backend_gives_the_diagrams_metrics(e2, cache_dir):
    """E2 on the compiled kernel: its own cache key, the backend in the metadata, and the
    Drake diagram's settling time within 2 % or one log sample.  (Measured: 1.5 % on the
    rule-sized step, 2.796 s against 2.755 s: the two paths agree to roundoff until the
    relay loop amplifies it, and the last crossing of the band edge moves with it.)"""
    k = X.run_experiment("e2_platform_step", cache_dir, backend="kernel")
    for case in ("tilt_step", "fixed_tilt"):
        rec = k.runs[(case, "closed")]
        assert rec.metadata["backend"] == "kernel"
        assert rec.metadata["key"] != e2.runs[(case, "closed")].metadata["key"]
        ek = k.metrics[case].closed.events[0].settling_time_s
        ed = e2.metrics[case].closed.events[0].settling_time_s
        log_period = e2.scenario_set.case(case).log_period_s
        assert abs(ek - ed) <= max(0.02 * ed, log_period + 1e-9)
    with pytest.raises(ValueError, match="backend"):
        X.run_experiment("e2_platform_step", cache_dir, backend="gpu")


@pytest.fixture(scope="module")
def full_kernel(cache_dir):
    return {name: X.run_experiment(name, cache_dir, backend="kernel") for name in X.EXPERIMENTS}


#: The closed loop's ripple of the measured ZMP (e1_load_steps.yaml: the band floor 0.002 is
#: about 4x it).
RIPPLE = 0.0005


@pytest.mark.slow
def test_slow_kernel_backend_reproduces_every_case(full, full_kernel):
    """Every E1-E6 case on the kernel against the Drake diagram: margins within 1.5 % or the
    ripple (0.0005, which decides at the in-reach margins of about 0.02), the same verdicts,
    and each settling time where the Drake run's band edge puts it.

    A settling time is ill-conditioned where the ZMP creeps along the band's edge: E6's two
    paths differ by 2e-4 in ZMP and 0.17 s (9 %) in settling.  The closed loop's measured ZMP
    ripples by about 0.0005 (the E1 scenario's note on its band floor), so a settling time is
    defined only to within the ripple: the kernel's time must lie between the Drake run's
    settling times into the band widened and narrowed by 0.0005, give or take one log sample
    of either grid (the kernel logs on whole 0.9 ms samples: 5.4 ms for a 5 ms request)."""
    for name, r in full.items():
        k = full_kernel[name]
        for case in r.scenario_set.cases:
            for loop in case.loops:
                md, mk = r.metrics[case.name].loops[loop], k.metrics[case.name].loops[loop]
                # A margin, like a settling time, is defined only to within the ripple.
                assert mk.margin == pytest.approx(md.margin, rel=0.015, abs=RIPPLE), (
                    name,
                    case.name,
                )
                log = r.log(case.name, loop)
                t, z = np.asarray(log.t), np.asarray(log["zmp"])[0]
                dt = max(case.log_period_s, 0.0009 * math.ceil(case.log_period_s / 0.0009 - 1e-9))
                # the steps (a periodic event has no settling time), on the same averaged
                # ZMP the run's own settling time is read from
                for ed, ek in zip(md.steps, mk.steps):
                    t0, t1 = ed.window_s
                    zref = md.zmp_reference
                    avg = ed.settling_average_s
                    wide = M.settling_time(t, z, zref, ed.band + RIPPLE, t0, t1, avg)
                    narrow = M.settling_time(t, z, zref, ed.band - RIPPLE, t0, t1, avg)
                    ts = ek.settling_time_s
                    if (
                        narrow is None or ts is None
                    ):  # near "never": both must agree at the wide edge
                        assert (ts is None) <= (wide is None or narrow is None), (name, case.name)
                        continue
                    assert wide - dt - 1e-9 <= ts <= narrow + dt + 1e-9, (name, case.name, ts)
        assert [c.verdict for c in k.claims] == [c.verdict for c in r.claims], name


@pytest.mark.slow
def test_slow_e5_is_judged_on_the_ankles_authority_and_tracking(full):
    """The amplitude the rule wants for the paper's 0.1 against what the ankle can make at
    0.25 Hz (travel, no-load speed, voltage): beyond it the verdict is infeasible; a pass
    needs the ankle inside its sliding band on at least the stated fraction."""
    r = full["e5_ankle_sinusoid"]
    for c in (c for c in r.claims if c.id.startswith("E5")):
        if c.bound is not None and c.bound.exceeded:
            assert c.verdict == "infeasible" and c.reason.startswith("infeasible: ankle amplitude")
        if c.verdict == "pass":
            inside = [v.value for e in c.evidence if e.item == "ankle" for v in e.values[:1]]
            assert inside and min(inside) >= TRACKING_INSIDE_MIN


#: What every amplitude rule's own run does against its target: ``on target`` within
#: RULE_MISS_MAX, ``clipped`` (the amplitude it wants is beyond the actuator: short of the
#: target, its claim infeasible) or ``misses`` (no amplitude can reach it: its claim
#: untested).  E2's rule is a closed form (static_tilt_shift, the fast E2 test).
RULE_OUTCOMES = {
    ("e3_platform_sinusoid", "one_sided"): "on target",
    ("e3_platform_sinusoid", "one_sided_in_reach"): "on target",
    ("e3_platform_sinusoid", "level_mean"): "on target",
    ("e4_combined", "sinusoid_and_masses"): "on target",
    ("e4_combined", "sinusoid_and_masses_in_reach"): "on target",
    ("e5_ankle_sinusoid", "no_ff"): "clipped",
    ("e5_ankle_sinusoid", "no_ff_in_reach"): "on target",
}


@pytest.mark.slow
def test_slow_every_amplitude_rule_meets_its_target(full):
    found = {}
    for name, r in full.items():
        for case, cm in r.metrics.items():
            rule = cm.amplitude_rule
            if rule is None or rule.from_case is not None or rule.measure == "static_tilt_shift":
                continue
            found[(name, case)] = rule
    assert set(found) == set(RULE_OUTCOMES)
    by_case = {case: c for c in _all_claims(full) for case in c.cases[:1]}
    for key, rule in found.items():
        outcome = RULE_OUTCOMES[key]
        if outcome == "on target":
            assert abs(rule.miss_fraction) <= RULE_MISS_MAX, (key, rule)
        elif outcome == "clipped":
            assert rule.clipped and rule.achieved < rule.target, (key, rule)
            assert by_case[key[1]].verdict == "infeasible"
        else:
            assert rule.miss_fraction > RULE_MISS_MAX, (key, rule)
            assert by_case[key[1]].verdict == "untested"


@pytest.mark.slow
def test_slow_e4_in_reach_scales_platform_and_masses_together(full):
    """The rule scales the platform and the 1 kg masses by one factor: with the platform alone
    the front mass's static shift m x / ((M + m) L/2) = 0.09 / (30.65 x 0.1) = 0.029 would
    already exceed the reach 0.0267.  Scaled as a whole, the run lands on its target and the
    claim is judged on the run's own margins (closed <= 0.5 x open), with the trunk inside
    its travel."""
    r = full["e4_combined"]
    c = _by_id(full)["E4.margin_in_reach"]
    m = r.metrics["sinusoid_and_masses_in_reach"]
    rule = m.amplitude_rule
    assert rule.scaled_foot_loads and abs(rule.miss_fraction) <= RULE_MISS_MAX
    loads = r.scenario_set.case("sinusoid_and_masses_in_reach").disturbances.foot_loads
    assert [ld.mass_kg for ld in loads] == [rule.factor * 1.0] * 2
    assert m.closed.limits.travel_fraction == 0.0
    assert c.verdict == ("pass" if m.closed.margin <= 0.5 * m.open.margin else "fail")
    assert zmp_value("", m.open.margin).number() in c.rescaled
    assert "(scaled with the platform)" in c.rescaled
    main = r.scenario_set.case("sinusoid_and_masses").disturbances.foot_loads
    assert [ld.mass_kg for ld in main] == [1.0, 1.0]  # the paper's masses, platform only
