"""The compiled single-support cascade against the Drake diagram it is set up from
(Caballero et al. 2004, sec. 4): the dynamics in every contact mode against
``SingleSupportModel``, the set-point shaper against ``shaped_reference_step``, and whole runs
(logs, verdicts, switch times, thresholds) against ``SingleSupportDiagram.simulate``.

Tolerances: the two paths run the same arithmetic up to summation order (the outer loop's
products run in numpy on the diagram), which the logs show at 1e-10 or below before any
event; an event's time is isolated on both to Drake's 1e-6 s, which bounds the later
differences.  Every pushed impulse is far (15 % or more) from its threshold.
"""

import warnings

import numpy as np
import pytest

from biped_zmp.controllers.trunk_reference_shaper import (
    TrunkReferenceShaperParams,
    shaped_reference_step,
)
from biped_zmp.design.single_support import design_single_support_regulator
from biped_zmp.experiments.impulse_study import (
    impulse_study,
    largest_survived_impulse,
    run_impulse,
)
from biped_zmp.model.single_support import FLAT, HEEL, TOE, SingleSupportModel
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.simulation.single_support import SingleSupportConfig, TrunkPush
from biped_zmp.simulation.single_support_fast import WITNESS_ISOLATION_S, prepare_fast
from biped_zmp.simulation.single_support_kernel import WORKSPACE_ROWS, evaluate, shaper_step

PARAMS = SingleSupportParams()
SIGNALS = ("true_zmp", "zmp", "motor_state", "motor_voltage_V", "trunk_motor_reference")


@pytest.fixture(scope="module")
def regulator():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a grid/system_norm discrepancy note
        return design_single_support_regulator(PARAMS).reduced_unscaled


def _base(regulator, duration_s=0.1):
    return SingleSupportConfig(
        params=PARAMS, regulator=regulator, push=TrunkPush(duration_s=duration_s)
    )


def _scaled_error(a, b):
    """max |a - b| per signal row over max(|a|, 1)."""
    return np.max(np.abs(a - b), axis=1) / np.maximum(np.max(np.abs(a), axis=1), 1.0)


@pytest.mark.parametrize("mode", [FLAT, TOE, HEEL])
def test_the_compiled_dynamics_are_the_models(mode):
    """xdot, the normal load, the moment and the cells at random states, voltages and pushes,
    against SingleSupportModel.evaluate (the equations of docs/single_support.md)."""
    model = SingleSupportModel(PARAMS)
    fast = prepare_fast(SingleSupportConfig(params=PARAMS, closed_loop=False))
    L1, L2, L3 = fast._L
    rng = np.random.default_rng(7)
    index = {FLAT: 0, TOE: 1, HEEL: 2}[mode]
    wk = np.zeros((WORKSPACE_ROWS, 4))
    for _ in range(20):
        x = model.rest_state() + np.concatenate(
            (
                [0.05 * rng.standard_normal() if mode != FLAT else 0.0],
                rng.uniform(-40.0, 40.0, 3),
                [0.5 * rng.standard_normal()],
                rng.uniform(-200.0, 200.0, 3),
            )
        )
        u = rng.uniform(-14.0, 14.0, 3)  # past the 12 V limit too
        push = float(rng.uniform(-80.0, 80.0))
        ref = model.evaluate(mode, x, u, (push, 0.0))
        xdot = np.zeros(8)
        normal, moment, rear, front = evaluate(
            fast._C, L1, L2, L3, int(index), x, *u, push, xdot, wk
        )
        assert np.allclose(xdot, np.asarray(ref["xdot"], float), rtol=1e-11, atol=1e-9)
        assert normal == pytest.approx(ref["normal_N"], rel=1e-12)
        assert moment == pytest.approx(ref["moment_N_m"], rel=1e-11, abs=1e-9)
        assert (rear, front) == pytest.approx(tuple(ref["cells"]), rel=1e-11, abs=1e-9)


def test_the_compiled_shaper_is_the_systems_step():
    p = TrunkReferenceShaperParams(
        acceleration_limit_motor_rad_s2=238.7,
        speed_limit_motor_rad_per_s=250.0,
        min_motor_rad=-300.0,
        max_motor_rad=560.0,
        initial_motor_rad=270.0,
    )
    SH = np.array([238.7, 250.0, -300.0, 560.0, p.tracking_time_constant_s, p.sample_period_s])
    rng = np.random.default_rng(3)
    for _ in range(200):
        pos, speed = rng.uniform(-310.0, 570.0), rng.uniform(-260.0, 260.0)
        cp, cs = rng.uniform(-320.0, 580.0), rng.uniform(-300.0, 300.0)
        want = shaped_reference_step(p, (pos, speed, 0.0), cp, cs)
        assert shaper_step(SH, pos, speed, cp, cs) == pytest.approx(want, rel=1e-13, abs=1e-12)


@pytest.mark.parametrize("closed_loop", [False, True])
def test_a_survived_push_runs_as_on_the_diagram(regulator, closed_loop):
    """2.5 N s in 0.1 s (the thresholds are 3.0 and 2.7 N s): the same log, sample by
    sample, on both paths."""
    base = _base(regulator)
    on_kernel, a = run_impulse(2.5, closed_loop, base=base, duration_s=0.6, backend="kernel")
    on_drake, b = run_impulse(2.5, closed_loop, base=base, duration_s=0.6, backend="drake")
    assert not on_kernel.rotated and not on_drake.rotated
    assert np.array_equal(a.t, b.t)
    for name in SIGNALS:
        assert np.all(_scaled_error(b[name], a[name]) < 1e-7), name
    assert on_kernel.max_abs_true_zmp == pytest.approx(on_drake.max_abs_true_zmp, abs=1e-8)


@pytest.mark.parametrize("closed_loop", [False, True])
def test_a_failing_push_rotates_the_foot_as_on_the_diagram(regulator, closed_loop):
    """3.5 N s in 0.1 s: the foot rotates about the toe at the same instant; run on, it lands
    at the same instant after the same number of switches."""
    base = _base(regulator)
    for stop in (True, False):
        on_kernel, a = run_impulse(
            3.5, closed_loop, base=base, duration_s=0.6, stop_on_rotation=stop, backend="kernel"
        )
        on_drake, b = run_impulse(
            3.5, closed_loop, base=base, duration_s=0.6, stop_on_rotation=stop, backend="drake"
        )
        assert on_kernel.rotated and on_drake.rotated
        assert (on_kernel.outcome, a.mode_state[2]) == (on_drake.outcome, b.mode_state[2])
        assert a.mode_state[0] == b.mode_state[0]
        # Switch times (first and last): Drake isolates a witness to WITNESS_ISOLATION_S.
        assert a.mode_state[[1, 3]] == pytest.approx(b.mode_state[[1, 3]], abs=2e-6)
        assert np.array_equal(a.t, b.t)
        assert np.all(_scaled_error(b["true_zmp"], a["true_zmp"]) < 1e-3)
        assert (
            np.max(np.abs(a["foot_angle"] - b["foot_angle"]))
            < 1e-3 * np.max(np.abs(b["foot_angle"]) + 1e-12) + 1e-12
        )
        assert np.array_equal(a["mode"], b["mode"])
    assert WITNESS_ISOLATION_S == 1e-6


def test_a_coarse_threshold_is_the_diagrams(regulator):
    base = _base(regulator)
    for closed in (False, True):
        kw = dict(rel_tol=0.2, base=base, duration_s=0.6)
        a = largest_survived_impulse(closed, (2.0, 4.0), backend="kernel", **kw)
        b = largest_survived_impulse(closed, (2.0, 4.0), backend="drake", **kw)
        assert (a.largest_survived_N_s, a.first_failing_N_s) == (
            b.largest_survived_N_s,
            b.first_failing_N_s,
        )
        assert [r.rotated for r in a.runs] == [r.rotated for r in b.runs]


@pytest.mark.slow
def test_the_four_second_thresholds_bracket_is_the_diagrams(regulator):
    """The 4 s push on both sides of the ZMP loop's threshold (177.5 / 179.8 N s, 2 % apart
    and so 1 % from it): the same verdicts, and the run past the rotation lands as on the
    diagram."""
    base = _base(regulator, 4.0)
    for impulse, rotates in ((174.0, False), (183.0, True)):
        a = run_impulse(impulse, True, base=base, duration_s=6.3, stop_on_rotation=False)
        b = run_impulse(
            impulse, True, base=base, duration_s=6.3, stop_on_rotation=False, backend="drake"
        )
        assert a[0].rotated == b[0].rotated == rotates
        assert a[1].mode_state[2] == b[1].mode_state[2]
        assert a[1].mode_state[[1, 3]] == pytest.approx(b[1].mode_state[[1, 3]], abs=1e-5)
        assert np.all(_scaled_error(b[1]["true_zmp"], a[1]["true_zmp"]) < 1e-3)


def test_bad_input_names_the_field(regulator):
    with pytest.raises(ValueError, match="backend"):
        run_impulse(1.0, False, base=_base(regulator), backend="gpu")
    with pytest.raises(ValueError, match="config"):
        prepare_fast("not a config")
    with pytest.raises(ValueError, match="duration_s"):
        prepare_fast(_base(regulator)).simulate(TrunkPush(), -1.0)


def test_the_study_runs_on_the_kernel_by_default(regulator):
    study = impulse_study((2.5, 3.5), rel_tol=0.5, base=_base(regulator), duration_s=0.6)
    assert study.open_loop.largest_survived_N_s == 2.5
    assert study.closed_loop.first_failing_N_s == 3.5


def _program(n):
    """A trunk program (step 10.8 ms, so that its steps do not align with 23-sample chunks):
    a 30 motor rad lean and back, its speed and acceleration those of the angle's sine."""
    step_s = 0.0108
    t = np.arange(n) * step_s
    w = 2.0 * np.pi / (n * step_s)
    return step_s, np.vstack(
        [30.0 * np.sin(w * t), 30.0 * w * np.cos(w * t), -30.0 * w * w * np.sin(w * t)]
    )


@pytest.mark.parametrize(
    "closed_loop, impulse_N_s, program",
    [(False, 2.0, None), (True, 40.0, None), (False, 2.0, "replace"), (True, 40.0, "additive")],
)
def test_a_run_in_chunks_is_the_run_in_one(regulator, closed_loop, impulse_N_s, program):
    """Resuming the loop from its saved state at inner-loop samples changes nothing: the
    same log, every row, to the last bit (a survived push open loop; closed loop a 40 N s,
    1 s push that tips the foot and lands it, so the chunks cross a rotation and a landing;
    both again with a trunk program, replacing the reference open loop as the re-planning
    loop's plan does, added to the ZMP loop's set point closed loop)."""
    base = _base(regulator, 1.0 if closed_loop else 0.1)
    cfg = SingleSupportConfig(
        params=PARAMS, regulator=regulator, closed_loop=closed_loop, push=base.push
    )
    fast = prepare_fast(cfg)
    push = TrunkPush(impulse_N_s, 0.3, base.push.duration_s)
    T, total = 0.0009, 2222  # 2 s, ended on a sample
    kw = {"stop_on_rotation": False}
    if program is not None:
        kw.update(trunk_program=_program(200), additive=program == "additive")
    whole, _ = fast.run_chunk(push, total * T, np.zeros(fast.resume_state_size()), **kw)
    state, chunks, m = np.zeros(fast.resume_state_size()), [], 0
    while True:
        m = min(m + 23, total)
        rows, status = fast.run_chunk(push, m * T, state, **kw)
        chunks.append(rows)
        if status or m >= total:
            break
    rows = np.hstack(chunks)
    assert rows.shape == whole.shape
    assert np.array_equal(rows, whole, equal_nan=True)
    if program is None:  # the one-chunk run is the run's log
        log = fast.simulate(push, total * T, stop_on_rotation=False)
        assert np.array_equal(whole[0], log.t)
        assert np.array_equal(whole[3:9], log["motor_state"])
        assert np.array_equal(state[20:24], log.mode_state)
        # Closed loop the foot rotated and landed within the run (two contact switches or more).
        assert (log.mode_state[2] >= 2) == closed_loop
    else:  # the program moved the trunk (a program that did nothing would test nothing)
        assert np.max(np.abs(whole[12] - _program(200)[1][0, 0])) > 5.0


def test_a_chunk_ending_off_the_sample_grid_is_refused(regulator):
    fast = prepare_fast(_base(regulator))
    state = np.zeros(fast.resume_state_size())
    with pytest.raises(ValueError, match="end_time_s"):
        fast.run_chunk(TrunkPush(), 0.1, state)  # 111.1 samples
    fast.run_chunk(TrunkPush(), 111 * 0.0009, state)


def test_an_additive_zero_program_is_the_closed_loop(regulator):
    """The additive trunk program adds to the ZMP loop's shaped set point: a zero program
    leaves the closed-loop run as it is; a program on an open loop in additive mode, or a
    replacing program on a closed one, is refused."""
    cfg = _base(regulator, 1.0)
    fast = prepare_fast(cfg)
    push = TrunkPush(20.0, 0.3, 1.0)
    whole = fast.simulate(push, 1667 * 0.0009)
    state = np.zeros(fast.resume_state_size())
    rows, _ = fast.run_chunk(
        push, 1667 * 0.0009, state, trunk_program=(0.01, np.zeros((3, 200))), additive=True
    )
    assert np.array_equal(rows[3:9], whole["motor_state"])
    with pytest.raises(ValueError, match="trunk_program"):
        fast.run_chunk(
            push,
            1667 * 0.0009,
            np.zeros(fast.resume_state_size()),
            trunk_program=(0.01, np.zeros((3, 200))),
        )
    open_fast = prepare_fast(SingleSupportConfig(params=PARAMS, closed_loop=False))
    with pytest.raises(ValueError, match="additive"):
        open_fast.run_chunk(
            push,
            1667 * 0.0009,
            np.zeros(open_fast.resume_state_size()),
            trunk_program=(0.01, np.zeros((3, 200))),
            additive=True,
        )
