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
import os

import numpy as np
import pytest

from biped_zmp.experiments import runs as X
from biped_zmp.experiments.claims import static_zmp_sensitivities
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.model.params import PrototypeParams
from biped_zmp.report.experiment_figures import plot_experiment
from biped_zmp.util.jsonio import to_jsonable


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
    (c,) = [c for c in result.claims if c["id"] == cid]
    assert set(c) == {"id", "claim", "paper", "model", "verdict", "note"}
    assert c["verdict"] in ("pass", "fail")
    return c


# --------------------------------------------------------------------------------------
# Fast: one E1 case, E2, caching, the metrics.json shape, figures.
# --------------------------------------------------------------------------------------


def test_e1_the_disturbance_is_the_static_load_shift(e1_case):
    """The open loop keeps the full static shift m x / (M + m) / (L/2) of the mass."""
    p = PrototypeParams()
    ld = e1_case.scenario_set.cases[0].disturbances.foot_loads[0]
    expected = ld.mass_kg * ld.position_m / (p.total_mass_kg + ld.mass_kg) / 0.1
    ev = e1_case.metrics["m05_front"]["loops"]["open"]["events"]
    assert ev[0]["open_loop_step"] == pytest.approx(expected, rel=0.02)
    assert ev[1]["open_loop_step"] == pytest.approx(-expected, rel=0.02)
    # The open loop never returns while the mass is on.
    assert ev[0]["settling_time_s"] is None


def test_e1_closed_loop_settles_in_1_to_3_s_after_placing_and_removing(e1_case):
    closed = e1_case.metrics["m05_front"]["loops"]["closed"]
    for ev in closed["events"]:
        assert ev["settling_time_s"] is not None, ev
        assert 1.0 <= ev["settling_time_s"] <= 3.0, ev  # paper: about 2 s
        assert abs(ev["final_deviation"]) <= ev["band"]
    c = _claim(e1_case, "E1.settling")
    assert c["verdict"] == "pass"


@pytest.mark.xfail(
    strict=True,
    reason="right-half-plane zero of eq. 9 (+4.5 rad/s): the "
    "trunk's first motion pushes the ZMP the wrong way, closed-loop peak 2-4 % "
    "above the open loop",
)
def test_e1_closed_loop_peak_below_open_loop(e1_case):
    cm = e1_case.metrics["m05_front"]["loops"]
    for evc, evo in zip(cm["closed"]["events"], cm["open"]["events"]):
        assert evc["peak_excursion"] < evo["peak_excursion"]


def test_e1_peak_claim_verdict_matches_the_metrics(e1_case):
    cm = e1_case.metrics["m05_front"]["loops"]
    below = all(
        c["peak_excursion"] < o["peak_excursion"]
        for c, o in zip(cm["closed"]["events"], cm["open"]["events"])
    )
    assert (_claim(e1_case, "E1.peak")["verdict"] == "pass") == below


def test_e1_sliding_band_statistics_are_reported(e1_case):
    sl = e1_case.metrics["m05_front"]["loops"]["closed"]["sliding"]
    for joint in ("ankle", "trunk"):
        assert 0.0 <= sl[joint]["fraction_outside"] <= 1.0
        assert sl[joint]["max_abs_phi"] > 0.0  # the inner loop chatters in its band
    _claim(e1_case, "E1.sliding")


def test_e2_closed_loop_settles_in_2_to_6_s(e2):
    ev = e2.metrics["tilt_step"]["loops"]["closed"]["events"][0]
    assert ev["settling_time_s"] is not None
    assert 2.0 <= ev["settling_time_s"] <= 6.0  # paper: about 4 s
    assert _claim(e2, "E2.settling")["verdict"] == "pass"
    # The open loop keeps the tilt's static shift (about 1.33 ZMP units per rad).
    shift = e2.metrics["tilt_step"]["loops"]["open"]["events"][0]["open_loop_step"]
    assert -0.035 < shift < -0.02


def test_reruns_reuse_the_cache_and_recompute_only_what_is_missing(cache_dir, e2, monkeypatch):
    calls = []
    real = X.simulate_run

    def counting(case, loop, set_name=""):
        calls.append((case.name, loop))
        return real(case, loop, set_name)

    monkeypatch.setattr(X, "simulate_run", counting)
    again = X.run_experiment("e2_platform_step", cache_dir)
    assert calls == []
    assert all(r.cached for r in again.runs.values())

    def physics(metrics):
        out = json.loads(json.dumps(to_jsonable(metrics)))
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


def test_an_interrupted_job_keeps_what_was_finished(tmp_path, monkeypatch):
    """Deleting one cached run (as if the job had been killed during it) recomputes that
    run only."""
    sset = load_scenario("e1_load_steps").subset(["m05_front"])
    short = dataclasses.replace(
        sset, cases=[dataclasses.replace(sset.cases[0], duration_s=1.5, log_period_s=0.005)]
    )
    X.run_experiment(short, tmp_path)
    files = sorted((tmp_path / "runs").glob("*.npz"))
    assert len(files) == 2
    open_key = X.run_key(short.cases[0], "open")
    (tmp_path / "runs" / f"{open_key}.npz").unlink()
    calls = []
    real = X.simulate_run
    monkeypatch.setattr(X, "simulate_run", lambda c, l, s="": calls.append(l) or real(c, l, s))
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
    assert {"paper", "model", "verdict", "note"} <= set(claim)
    assert back["model_fingerprint"] == X.model_fingerprint()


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
    cm = result.metrics["my_push"]["loops"]
    assert set(cm) == {"closed", "open"}
    p = PrototypeParams()
    expected = 0.7 * -0.05 / (p.total_mass_kg + 0.7) / 0.1
    assert cm["open"]["events"][0]["open_loop_step"] == pytest.approx(expected, rel=0.05)
    assert len(plot_experiment(result, tmp_path / "out")) == 2


# --------------------------------------------------------------------------------------
# Slow: the full claim set.
# --------------------------------------------------------------------------------------

AUTHORITY = (
    "trunk authority: eq. 9's DC gain with the trunk's travel moves the ZMP by about "
    "+-0.04 (less far from the SMART centre), so the set point saturates"
)
RHP_ZERO = (
    "right-half-plane zero of eq. 9 (+4.5 rad/s): the trunk's first motion pushes the "
    "ZMP the wrong way"
)

E1_SETTLING_NOT_REPRODUCED = {
    ("m1_front", 0): AUTHORITY,
    ("m2_front", 0): AUTHORITY,
    ("m2_rear", 0): AUTHORITY,
}
E1_CASES = ["m05_front", "m05_rear", "m1_front", "m1_rear", "m2_front", "m2_rear"]


@pytest.fixture(scope="module")
def full(cache_dir):
    return {name: X.run_experiment(name, cache_dir, jobs=2) for name in X.EXPERIMENTS}


def _e1_params():
    out = []
    for case in E1_CASES:
        for k, event in enumerate(("placed", "removed")):
            reason = E1_SETTLING_NOT_REPRODUCED.get((case, k))
            marks = [pytest.mark.slow]
            if reason:
                marks.append(pytest.mark.xfail(strict=True, reason=reason))
            out.append(pytest.param(case, k, marks=marks, id=f"{case}-{event}"))
    return out


@pytest.mark.parametrize("case, k", _e1_params())
def test_slow_e1_settling_1_to_3_s(full, case, k):
    ev = full["e1_load_steps"].metrics[case]["loops"]["closed"]["events"][k]
    assert ev["settling_time_s"] is not None and 1.0 <= ev["settling_time_s"] <= 3.0, ev


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=RHP_ZERO)
@pytest.mark.parametrize("case", E1_CASES)
def test_slow_e1_closed_peak_below_open(full, case):
    cm = full["e1_load_steps"].metrics[case]["loops"]
    for c, o in zip(cm["closed"]["events"], cm["open"]["events"]):
        assert c["peak_excursion"] < o["peak_excursion"]


@pytest.mark.slow
def test_slow_e1_sliding_surfaces_attract(full):
    r = full["e1_load_steps"]
    for case in r.scenario_set.cases:
        sl = r.metrics[case.name]["loops"]["closed"]["sliding"]
        for joint in ("ankle", "trunk"):
            assert 1 - sl[joint]["fraction_outside"] >= case.metrics.sliding_inside_fraction_min
            assert sl[joint]["longest_exit_s"] <= case.metrics.sliding_exit_max_s
    assert _claim(r, "E1.sliding")["verdict"] == "pass"


@pytest.mark.slow
def test_slow_e2_settling_2_to_6_s(full):
    ev = full["e2_platform_step"].metrics["tilt_step"]["loops"]["closed"]["events"][0]
    assert ev["settling_time_s"] is not None and 2.0 <= ev["settling_time_s"] <= 6.0


@pytest.mark.slow
def test_slow_e3_open_loop_margin_is_about_0_2(full):
    """The scenario's own calibration (documented in the YAML)."""
    cm = full["e3_platform_sinusoid"].metrics["level_mean"]["loops"]
    assert 0.18 <= cm["open"]["margin"] <= 0.22


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="zero-mean ZMP disturbance (nothing to reject), "
    "|S| = 1.77 at 0.5 Hz (RHP zero limits the bandwidth to about 1 rad/s) and "
    "the trunk's +-0.04 authority against a 0.2 amplitude",
)
def test_slow_e3_closed_over_open_margin_0_35_to_0_65(full):
    cm = full["e3_platform_sinusoid"].metrics["level_mean"]["loops"]
    assert 0.35 <= cm["closed"]["margin"] / cm["open"]["margin"] <= 0.65


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=AUTHORITY + ": a mean of -0.086 cannot be rejected")
def test_slow_e3_tilted_mean_is_rejected(full):
    cm = full["e3_platform_sinusoid"].metrics["tilted_mean"]["loops"]
    assert abs(cm["closed"]["mean_deviation"]) <= 0.1 * abs(cm["open"]["mean_deviation"])


@pytest.mark.slow
def test_slow_e4_margin_at_most_0_1(full):
    r = full["e4_combined"]
    assert r.metrics["rotation_and_masses"]["loops"]["closed"]["margin"] <= 0.1
    assert _claim(r, "E4.margin")["verdict"] == "pass"


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="sign: in this model's conventions ankle and trunk "
    "motor motions move the ZMP the same way, so K_FF = +1.25 adds to the "
    "disturbance (static cancellation needs K_FF = -4.5)",
)
def test_slow_e5_feedforward_improves_margin_2x(full):
    m = full["e5_ankle_sinusoid"].metrics
    assert m["no_ff"]["loops"]["closed"]["margin"] >= 2.0 * m["ff"]["loops"]["closed"]["margin"]


@pytest.mark.slow
def test_slow_e5_sign_check_feedforward_of_the_other_sign_helps(full):
    """The reason given for E5: K_FF = -1.25 does improve the margin (and +1.25 worsens it)."""
    m = full["e5_ankle_sinusoid"].metrics
    no_ff = m["no_ff"]["loops"]["closed"]["margin"]
    assert m["ff_opposite_sign"]["loops"]["closed"]["margin"] < no_ff
    assert m["ff"]["loops"]["closed"]["margin"] > no_ff
    s = static_zmp_sensitivities()
    assert s["ankle_per_motor_rad"] < 0 and s["trunk_per_motor_rad"] < 0


@pytest.mark.slow
def test_slow_e6_switching_both_ways_and_stable(full):
    c = full["e6_switching"].metrics["scheduled"]["loops"]["closed"]
    assert {e["to"] for e in c["switching"]} == {0, 1}
    assert all(e["settling_time_s"] is not None for e in c["events"])
    assert c["time_outside_support_s"] == 0.0
    for j in c["set_point_jumps"]["position"]:
        assert j["ratio"] <= 2.0  # the position set point is continuous


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="the speed set point (eq. 17's output) steps at the "
    "centre-to-end switch: the incoming regulator is conditioned to the outgoing "
    "one's output at the switch sample only",
)
def test_slow_e6_no_jump_in_the_speed_set_point(full):
    c = full["e6_switching"].metrics["scheduled"]["loops"]["closed"]
    for j in c["set_point_jumps"]["speed"]:
        assert j["ratio"] <= 2.0


@pytest.mark.slow
def test_slow_every_claim_has_numbers_and_a_reason_when_it_fails(full):
    for r in full.values():
        for c in r.claims:
            assert any(ch.isdigit() for ch in c["model"]), c
            if c["verdict"] == "fail":
                assert c["note"], c
