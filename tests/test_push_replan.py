"""The push-force estimator, the trunk's linear-program pieces and the re-planning loop on one
foot (Caballero et al. 2004, sec. 4, eq. 2).

The estimator is checked against the true push force passed through the force sensor's
filter F(s) (scipy's lsim on the logged force: an independent discretisation), on runs where
the trunk is held and where the ZMP loop leans it back to its travel limit.  Its tolerance,
1 % of the push's peak force, is the rigid model's terms beyond eq. 2's expansion at the
trunk's angle (measured 0.001 N with the trunk held, 0.33 N of 59 N at the full lean).
"""

import copy
import dataclasses
import math
import subprocess
import sys
import types
import warnings

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.signal import lsim

from biped_zmp.design.push_force_estimator import PushForceEstimator, sensor_filter_lag_s
from biped_zmp.design.single_support import design_single_support_regulator, servo_model
from biped_zmp.design.trunk_lp import trunk_coefficients, trunk_table
from biped_zmp.experiments.claims_single_support import quasi_static_push_claim
from biped_zmp.experiments.impulse_study import (
    PushDurationRow,
    inner_loop_rows,
    largest_survived_impulse,
    push_duration_table,
)
from biped_zmp.experiments.push_replan import (
    ReplanningLoop,
    ReplanParams,
    TrunkReplanner,
    run_replanning,
)
from biped_zmp.experiments.push_replan_study import (
    REPLAN_VARIANTS,
    replan_check,
    replan_threshold,
    replan_variants,
)
from biped_zmp.experiments.push_replan_system import build_single_support_replanning_diagram
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.single_support_reduced import single_support_eq2, trunk_eq2
from biped_zmp.report.single_support_report import single_support_table
from biped_zmp.simulation.single_support import SingleSupportConfig, TrunkPush
from biped_zmp.simulation.single_support_fast import prepare_fast

PARAMS = SingleSupportParams()
T = 0.0009


@pytest.fixture(scope="module")
def regulator():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a grid/system_norm discrepancy note
        return design_single_support_regulator(PARAMS).reduced_unscaled


def test_the_sensor_lag_is_the_filters_group_delay():
    # F(s) = a0 / (s^4 + ... + a1 s + a0): the phase at low frequency is -w a1 / a0.
    den = np.array(ForceSensorParams().filter_denominator)
    w = 1e-3
    phase = np.angle(den[-1] / np.polyval(den, 1j * w))
    assert sensor_filter_lag_s() == pytest.approx(-phase / w, rel=1e-6)
    assert sensor_filter_lag_s() == pytest.approx(0.0792, abs=1e-4)


def test_the_constants_meet_their_stated_bounds():
    """The re-plan period and horizon are bounds the values satisfy, not values computed from
    them: the period at most a quarter of the estimate's lag (79.2 ms / 4 = 19.8 ms: up to
    22 samples; 20 used), the horizon at least three time constants of eq. 2's
    right-half-plane zero (3 / 2.15 rad/s = 1.395 s: 78 steps or more; 80 used); the lead is
    the lag."""
    rp = REPLAN_VARIANTS["floor_lead"]
    lag_s = sensor_filter_lag_s()
    z = trunk_eq2(PARAMS).zero_rad_s
    assert z == pytest.approx(2.15, abs=0.01)
    assert rp.step_s <= lag_s / 4.0
    assert rp.horizon_steps * rp.step_s >= 3.0 / z
    # The bounds' extreme values (what "a quarter of the lag" and "3 / z" would compute to).
    assert math.floor(lag_s / 4.0 / T) == 22 and math.ceil(3.0 / z / rp.step_s) == 78
    assert rp.lag_s == lag_s


def test_the_lead_is_the_runs_own_sensor_filters_lag():
    """A configuration with a slower force-sensor filter (F(s/2): twice the lag) runs the
    check's variant with that filter's lag as its lead, not the default filter's."""
    den = np.array(ForceSensorParams().filter_denominator)
    slow = ForceSensorParams(
        foot=PARAMS.foot, filter_denominator=tuple(den * 0.5 ** np.arange(len(den)))
    )
    assert sensor_filter_lag_s(slow) == pytest.approx(2.0 * sensor_filter_lag_s(), rel=1e-12)
    assert replan_variants(slow)["floor_lead"].lag_s == sensor_filter_lag_s(slow)
    cfg = SingleSupportConfig(params=PARAMS, closed_loop=False, sensors=slow)
    alone = types.SimpleNamespace(first_failing_N_s=5.0, largest_survived_N_s=4.0)
    check = replan_check(alone, 1.0, 20 * T, base=cfg)
    assert check.lead_s == sensor_filter_lag_s(slow)


def test_the_table_is_eq2_and_the_bounds_coefficients():
    """At its grid points the table is eq. 2 (closed form) and, at the centre, the upright
    coefficients the bound uses; in between, linear interpolation of the static ZMP stays
    within 1e-3 of the half-foot of eq. 2's exact value."""
    tb = trunk_table(PARAMS)
    c = PARAMS.motor_centres_rad
    for g in tb.trunk_motor_rad[::10]:
        e = single_support_eq2(PARAMS, (c[0], g, c[2]))
        assert tb.at("zmp_static", g) == pytest.approx(e.zmp_static, abs=1e-12)
        assert tb.at("zmp_per_motor_rad_s2", g) == pytest.approx(-e.alpha_3, rel=1e-12)
    mid = 0.5 * (tb.trunk_motor_rad[:-1] + tb.trunk_motor_rad[1:])
    exact = [single_support_eq2(PARAMS, (c[0], g, c[2])).zmp_static for g in mid]
    assert np.max(np.abs(tb.at("zmp_static", mid) - exact)) < 1e-3
    up = trunk_coefficients(PARAMS)
    assert up.zmp_per_motor_rad_s2[1] == pytest.approx(
        servo_model(PARAMS).zmp_per_motor_rad_s2[1], rel=1e-6
    )


def _estimate(cfg, push, duration_s):
    fast = prepare_fast(cfg)
    state = np.zeros(fast.resume_state_size())
    rows, _ = fast.run_chunk(
        push, round(duration_s / T) * T, state, stop_on_rotation=False, log_period_s=T
    )
    est = PushForceEstimator(cfg.params, ForceSensorParams(foot=cfg.params.foot), T)
    x = est.initial_state(rows[3:9, 0])
    f_hat = np.empty(rows.shape[1])
    for j in range(rows.shape[1]):
        x = est.update(x, rows[3:9, j])
        f_hat[j] = est.force_N(x, rows[2, j])
    den = np.array(ForceSensorParams().filter_denominator)
    _, filtered, _ = lsim((den[-1:], den), rows[15], rows[0])
    return rows, f_hat, filtered


@pytest.mark.parametrize(
    "closed_loop, impulse_N_s, duration_s",
    [(False, 8.0, 0.3), (False, 31.0, 1.0), (True, 25.0, 1.0)],
)
def test_the_force_estimate_is_the_push_through_the_sensor_filter(
    regulator, closed_loop, impulse_N_s, duration_s
):
    cfg = SingleSupportConfig(params=PARAMS, regulator=regulator, closed_loop=closed_loop)
    rows, f_hat, filtered = _estimate(
        cfg, TrunkPush(impulse_N_s, 0.3, duration_s), 1.3 + duration_s
    )
    peak = np.max(rows[15])
    assert np.max(np.abs(f_hat - filtered)) < 0.01 * peak
    # The estimate is F(s)'s output, not the push itself: it lags it (a counterfactual that
    # fails, so the comparison above is not one any smooth signal passes).
    assert np.max(np.abs(f_hat - rows[15])) > 0.1 * peak
    if closed_loop:
        assert np.max(rows[4]) > 500.0  # the trunk leaned far back: the posture-dependent terms


def test_the_estimate_inside_a_replanning_run_is_the_push_through_the_filter():
    """The estimate the re-planning loop plans with (``ReplanRun.force_estimate_N``, one per
    logged sample), on a 1 s push of 33 N s that the loop leans the trunk back against,
    against scipy's lsim of F(s) on the logged push force: within 1 % of the peak force
    (measured 0.026 N of 51.8 N); it lags the push (the raw force is not within 10 %)."""
    fast = prepare_fast(SingleSupportConfig(params=PARAMS, closed_loop=False))
    run = run_replanning(fast, TrunkPush(33.0, 0.3, 1.0), 2.0, REPLAN_VARIANTS["floor_lead"])
    n = run.force_estimate_N.shape[0]
    assert not run.rotated and n == run.log.shape[1] - 1  # none at the last sample
    den = np.array(ForceSensorParams().filter_denominator)
    _, filtered, _ = lsim((den[-1:], den), run.log[15], run.log[0])
    peak = np.max(run.log[15])
    err = np.max(np.abs(run.force_estimate_N - filtered[:n]))
    assert err < 0.01 * peak
    assert np.max(np.abs(run.force_estimate_N - run.log[15, :n])) > 0.1 * peak
    assert np.max(run.log[4]) - run.log[4, 0] > 50.0  # the trunk leaned (64): the posture terms act


def test_a_plan_at_rest_holds_and_a_held_push_leans_the_trunk_back():
    planner = TrunkReplanner(PARAMS, ReplanParams(terminal_weight=1.0))
    rest = np.array([*PARAMS.motor_centres_rad, 0.0, 0.0, 0.0])
    plan = planner.plan(0.0, rest, 0.0, 0.0)
    # At rest with no push the plan holds the trunk, up to the table's interpolation of the
    # static ZMP (1e-3 of the half-foot, above: that much margin, or 1e-3 / |alpha_1| of lean).
    assert plan.margin == pytest.approx(1.0, abs=1e-3)
    alpha_1 = abs(trunk_coefficients(PARAMS).zmp_per_motor_rad[1])
    assert np.max(np.abs(plan.trunk_motor_rad - rest[1])) < 1e-3 / alpha_1
    plan = planner.plan(0.0, rest, 25.0, 0.0)
    # Leaning back is a larger trunk motor angle; the plan ends at rest, within 12 V.
    assert plan.trunk_motor_rad[-1] > rest[1] + 100.0
    assert plan.trunk_speed_motor_rad_s[-1] == pytest.approx(0.0, abs=1e-6)
    assert plan.overload_V == pytest.approx(0.0, abs=1e-9)
    assert 0.0 < plan.margin < 1.0 - 25.0 * trunk_coefficients(PARAMS).zmp_per_N + 1e-9


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="predictor"):
        ReplanParams(predictor="oracle")
    with pytest.raises(ValueError, match="replan_samples"):
        ReplanParams(replan_samples=0)
    with pytest.raises(ValueError, match="variant"):
        replan_threshold("best", 1.0)
    fast = prepare_fast(SingleSupportConfig(params=PARAMS))
    with pytest.raises(ValueError, match="fast"):
        run_replanning(fast, TrunkPush(1.0), 0.5)


@pytest.mark.slow
def test_the_terminal_rest_plan_takes_a_four_second_push_the_inner_loop_alone_cannot():
    """140 N s over 4 s: the inner loop alone (trunk held) tips the foot; the re-planning
    loop (the push held at its estimate, the final rest's margin weighted) keeps it flat."""
    cfg = SingleSupportConfig(params=PARAMS, closed_loop=False)
    fast = prepare_fast(cfg)
    push = TrunkPush(140.0, 0.3, 4.0)
    held = fast.simulate(push, 6.3)
    assert held.outcome.status == "tipped"
    run = run_replanning(fast, push, 6.3, ReplanParams(terminal_weight=1.0, plan_from="reference"))
    assert not run.rotated


@pytest.mark.slow
def test_the_led_floor_plan_takes_a_one_second_push_the_inner_loop_alone_cannot():
    """32.5 N s over 1 s, between the inner loop alone's threshold bracket (31.2-31.8 N s)
    and the `floor_lead` loop's (33.6-34.2): with the trunk held the foot tips, with the
    re-planning loop it stays flat."""
    cfg = SingleSupportConfig(params=PARAMS, closed_loop=False)
    fast = prepare_fast(cfg)
    push = TrunkPush(32.5, 0.3, 1.0)
    assert fast.simulate(push, 3.3).outcome.status == "tipped"
    run = run_replanning(fast, push, 3.3, REPLAN_VARIANTS["floor_lead"])
    assert not run.rotated
    # It is the hip strategy in small: a lean back started within 0.1 s of the onset, then
    # braked (the trunk accelerated toward the push) while the push peaks.
    t, ref = run.log[0], run.log[14]
    assert np.max(ref[(t > 0.3) & (t < 0.4)]) > 100.0
    assert np.min(ref[(t > 0.6) & (t < 1.0)]) < -100.0


def test_the_warm_started_plan_is_scipys_cold_plan_of_the_same_lp():
    """The stored pattern filled with one re-plan's values, solved by highspy from the last
    re-plan's basis, is the plan scipy's linprog finds cold on the same matrix (an
    independent assembly: the pattern's CSR against linprog's own parsing)."""
    replan = REPLAN_VARIANTS["floor_lead"]
    planner = TrunkReplanner(PARAMS, replan)
    n = replan.horizon_steps
    state = np.array([*PARAMS.motor_centres_rad, 0.0, 3.0, 0.0])
    state[1] += 5.0
    nominal = state[1] + np.linspace(0.0, 10.0, n + 1)
    speeds = np.linspace(2.0, 0.0, n + 1)
    first = planner.plan(0.0, state, 20.0, 1.0, nominal, speeds)
    warm = planner.plan(0.0, state, 21.0, 1.0, nominal, speeds, warm_start=first)
    vals, row_lo, row_hi, col_lo, col_hi = planner._branch(state, 21.0, 1.0, nominal, speeds)
    A = planner._matrix(vals)
    eq = row_lo == row_hi
    res = linprog(
        planner.cost,
        A_ub=A[~eq],
        b_ub=row_hi[~eq],
        A_eq=A[eq],
        b_eq=row_hi[eq],
        bounds=list(zip(col_lo, col_hi)),
        method="highs",
    )
    assert res.status == 0
    assert warm.trunk_motor_rad == pytest.approx(res.x[: n + 1], abs=1e-6)
    assert warm.trunk_acceleration_motor_rad_s2 == pytest.approx(
        res.x[2 * (n + 1) : 3 * n + 2], abs=1e-6
    )
    assert abs(warm.margin - first.margin) > 1e-3  # a different LP from the basis's


def _inner_loop_alone_at(duration_s: float):
    """The inner loop alone's threshold for a ``duration_s`` push by the impulse study's own
    bisection (grid, tolerance and run length as ``push_duration_table``'s), with the
    configuration, the compiled runner and the run length it used."""
    cfg = SingleSupportConfig(
        params=PARAMS, closed_loop=False, push=TrunkPush(duration_s=duration_s)
    )
    fast = prepare_fast(cfg)
    run_s = 0.3 + duration_s + 2.0
    grid = tuple(2.0 / np.pi * f * duration_s for f in (20.0, 35.0, 50.0, 65.0, 80.0))
    return cfg, fast, run_s, largest_survived_impulse(False, grid, base=cfg, duration_s=run_s)


@pytest.mark.parametrize("duration_s", [1.0, pytest.param(4.0, marks=pytest.mark.slow)])
def test_the_replanning_check_survives_where_the_inner_loop_alone_tips(duration_s):
    """A quasi-static push at the inner loop alone's first failing impulse by the impulse
    study's own bisection (grid, tolerance and run length as ``push_duration_table``'s): the
    inner loop alone tips there (the counterfactual), the re-planning loop keeps the foot
    flat, and the report's verdict follows the check's."""
    cfg, fast, run_s, alone = _inner_loop_alone_at(duration_s)
    push = TrunkPush(alone.first_failing_N_s, 0.3, duration_s)
    assert fast.simulate(push, run_s).outcome.status == "tipped"
    check = replan_check(alone, duration_s, run_s, base=cfg, fast=fast)
    assert check.impulse_N_s == alone.first_failing_N_s and check.survived
    assert check.replans == -(-int(round(run_s / T)) // 20)  # every 20 samples, from 0
    # What the actuators did: the peak true ZMP is below the tipping edge (1) as the verdict
    # says; at 1 s no plan overloads and the trunk amplifier never reaches its rail (measured
    # peak 0.946: a tight pass); at 4 s it does, after the push (0 % of the push window,
    # 18.7 % of the run), while the plans overload by 0.035 V at most.
    assert 0.0 < check.peak_true_zmp < 1.0 and check.backend == "kernel"
    assert 0.0 <= check.trunk_on_rail_fraction <= 1.0
    assert 0.0 <= check.trunk_on_rail_fraction_run <= 1.0
    if duration_s == 1.0:
        assert check.peak_true_zmp > 0.9
        assert check.planned_overload_max_V == 0.0 and check.trunk_on_rail_fraction_run == 0.0
    else:
        assert check.trunk_on_rail_fraction_run > 0.1
    sec = {
        "durations": [{"push_duration_s": duration_s}],
        "replanning_check": [{**check.__dict__, "survived": check.survived}],
    }
    assert "the foot stays flat" in single_support_table({"single_support": sec}).note
    # The claim's verdict follows the check's fields, judged as a held-out duration
    # (tests/test_claims_single_support.py has the verdicts on synthetic inputs): at 1 s a
    # pass; at 4 s untested, its plans overloading.
    row = PushDurationRow(duration_s, alone, alone, 0.3, run_s)
    claim = quasi_static_push_claim([row], [check], held_out_s=(duration_s,))
    assert claim.verdict == ("pass" if duration_s == 1.0 else "untested")
    if duration_s == 1.0:
        tipped = dataclasses.replace(check, rotated=True, rotation_time_s=1.0)
        verdict = quasi_static_push_claim([row], [tipped], held_out_s=(duration_s,)).verdict
        assert verdict == "fail"
    with pytest.raises(ValueError, match="first_failing_N_s"):
        replan_check(dataclasses.replace(alone, first_failing_N_s=np.inf), 1.0, 3.3)


@pytest.mark.slow
def test_a_held_out_two_second_push_the_inner_loop_alone_tips_leaves_the_foot_flat():
    """A duration the variant was not chosen on (it was chosen on 0.1, 0.3, 1 and 4 s): a 2 s
    half-sine at the inner loop alone's first failing impulse by the impulse study's own
    bisection (measured 62.47 survived / 63.66 N s tips).  The inner loop alone tips there;
    `floor_lead` keeps the foot flat (it also does at 66.8 and 70.0 N s)."""
    duration_s = 2.0
    cfg, fast, run_s, alone = _inner_loop_alone_at(duration_s)
    assert np.isfinite(alone.first_failing_N_s)
    push = TrunkPush(alone.first_failing_N_s, 0.3, duration_s)
    assert fast.simulate(push, run_s).outcome.status == "tipped"
    check = replan_check(alone, duration_s, run_s, base=cfg, fast=fast)
    assert check.impulse_N_s == alone.first_failing_N_s and check.survived
    # ... but not as the plan assumed (measured: plans 1.28 V over, the trunk amplifier on
    # its rail 35.6 % of the push): the claim counts it untested.
    assert check.planned_overload_max_V > 0.0 and check.trunk_on_rail_fraction > 0.0
    row = PushDurationRow(duration_s, alone, alone, 0.3, run_s)
    claim = quasi_static_push_claim([row], [check], held_out_s=(duration_s,))
    assert claim.verdict == "untested"


def test_the_held_out_bisection_is_the_tables_own():
    """The inner loop alone's threshold at a duration outside the table comes from the same
    rule as the table's (grid, tolerance, run length): the same runs, bit for bit."""
    kw = {"rel_tol": 0.05, "base": SingleSupportConfig(params=PARAMS)}
    (table,) = push_duration_table((0.1,), trajectory_bound=False, **kw)
    (held,) = inner_loop_rows((0.1,), **kw)
    assert held.open_loop == table.open_loop and held.run_duration_s == table.run_duration_s
    with pytest.raises(ValueError, match="durations_s"):
        inner_loop_rows((20.0,))


def test_the_drake_system_and_its_compiled_twin_agree():
    """The re-planning loop as a Drake system in the cascade's diagram, against the same loop
    around the compiled cascade run in chunks: a 1 s push of 20 N s, 0.7 s (the trunk leans
    back 14 motor rad; 39 re-plans, one every 20 samples from 0), logged at every sample.  Measured 4e-13 on the motor
    state (the diagram's outer products summed in another order); the re-plans see inputs
    that close and their linear programs return the same plans."""
    rp = REPLAN_VARIANTS["floor_lead"]
    push = TrunkPush(20.0, 0.3, 1.0)
    cfg = SingleSupportConfig(params=PARAMS, closed_loop=False, push=push, log_period_s=T)
    diagram, system = build_single_support_replanning_diagram(cfg, rp)
    duration_s = 778 * T  # 0.7 s, ended on a sample as the twin's chunks are
    log = diagram.simulate(duration_s)
    run = run_replanning(
        prepare_fast(SingleSupportConfig(params=PARAMS, closed_loop=False)), push, 0.7, rp
    )
    assert log.t.shape[0] == run.log.shape[1]
    assert np.array_equal(log.t, run.log[0])
    scale = np.maximum(np.max(np.abs(run.log[3:9]), axis=1), 1.0)
    assert np.all(np.max(np.abs(log["motor_state"] - run.log[3:9]), axis=1) / scale < 1e-9)
    assert np.max(np.abs(log["trunk_motor_reference"] - run.log[12:15])) < 1e-6
    assert np.max(np.abs(log["zmp"][0] - run.log[2])) < 1e-9
    assert np.max(run.log[4]) > 280.0  # the plans moved the trunk
    assert len(run.records) == 39  # ceil(778 / 20)


# Two copies of the loop re-planning in two threads (a 1 us switch interval: the threads
# alternate between any two bytecodes), each on its own recorded run; the copies are the
# Drake system's context and its clone.  With one HiGHS object shared by the copies this
# crashed (a segfault), so it runs in a process of its own.
_THREADED_COPIES = """
import sys, threading
import numpy as np
from biped_zmp.experiments.push_replan_study import REPLAN_VARIANTS
from biped_zmp.experiments.push_replan_system import ReplanningTrunkReference
from biped_zmp.simulation.single_support import SingleSupportConfig

logs = np.load(sys.argv[1])
system = ReplanningTrunkReference(
    SingleSupportConfig(closed_loop=False), REPLAN_VARIANTS["floor_lead"]
)
context = system.CreateDefaultContext()
loops = {"a": system.loop(context), "b": system.loop(context.Clone())}
out = {}

def run(name):
    log, loop = logs[name], loops[name]
    out[name] = np.array([loop.sample(log[0, c], log[2, c], log[3:9, c]) for c in range(log.shape[1])])
    out[name + "_records"] = np.array([[r.force_N, r.margin, r.overload_V] for r in loop.records])

sys.setswitchinterval(1e-6)
threads = [threading.Thread(target=run, args=(name,)) for name in loops]
for t in threads:
    t.start()
for t in threads:
    t.join()
np.savez(sys.argv[2], **out)
"""


def _replay(loop, log):
    """The references and the re-plans' records of ``loop`` fed ``log``'s samples."""
    refs = [loop.sample(log[0, c], log[2, c], log[3:9, c]) for c in range(log.shape[1])]
    records = [[r.force_N, r.margin, r.overload_V] for r in loop.records]
    return np.array(refs), np.array(records)


def test_copies_of_the_loop_replan_on_their_own(tmp_path):
    """Copies of the re-planning loop (``copy.deepcopy``; Drake's context and its clone)
    re-planning interleaved, each on its own recorded run (20 and 30 N s pushes, 0.4 s: 23
    re-plans each), return exactly the references and re-plans each returns alone:
    interleaved sample by sample in this process, and in two threads."""
    rp = REPLAN_VARIANTS["floor_lead"]
    fast = prepare_fast(SingleSupportConfig(params=PARAMS, closed_loop=False))
    logs = {
        name: run_replanning(fast, TrunkPush(impulse, 0.3, 1.0), 0.4, rp).log
        for name, impulse in (("a", 20.0), ("b", 30.0))
    }
    sensors = ForceSensorParams(foot=PARAMS.foot)
    rest = fast.initial_motor_state()
    alone = {
        name: _replay(ReplanningLoop(PARAMS, sensors, rp, rest), log) for name, log in logs.items()
    }
    assert len(alone["a"][1]) == 23 and not np.array_equal(alone["a"][0], alone["b"][0])
    # Interleaved sample by sample.
    a = ReplanningLoop(PARAMS, sensors, rp, rest)
    loops = {"a": a, "b": copy.deepcopy(a)}
    refs = {name: [] for name in loops}
    for c in range(logs["a"].shape[1]):
        for name, loop in loops.items():
            log = logs[name]
            refs[name].append(loop.sample(log[0, c], log[2, c], log[3:9, c]))
    for name, loop in loops.items():
        records = [[r.force_N, r.margin, r.overload_V] for r in loop.records]
        assert np.array_equal(np.array(refs[name]), alone[name][0])
        assert np.array_equal(np.array(records), alone[name][1], equal_nan=True)
    # In two threads, on the Drake system's context and its clone.
    np.savez(tmp_path / "logs.npz", **logs)
    child = subprocess.run(
        [
            sys.executable,
            "-c",
            _THREADED_COPIES,
            str(tmp_path / "logs.npz"),
            str(tmp_path / "out.npz"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert child.returncode == 0, (
        f"the threaded copies' process: {child.returncode}, {child.stderr[-2000:]}"
    )
    out = np.load(tmp_path / "out.npz")
    for name in loops:
        assert np.array_equal(out[name], alone[name][0])
        assert np.array_equal(out[name + "_records"], alone[name][1], equal_nan=True)
