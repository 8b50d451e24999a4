"""The bumpless transfer's closed forms (output continuity and first-difference identities on
random states, the observability least-squares solution against an independent KKT solve) and
the one outer-loop law's transfer modes, freeze and parameters."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from biped_zmp.controllers.bumpless_transfer import (
    EXACT_SAMPLES,
    held_error_response,
    limited_transfer_map,
    observability_matrix,
    predicted_outputs,
    tail_gramian,
    transfer_map,
)
from biped_zmp.controllers.outer_loop_law import outer_loop_constants, outer_loop_law
from biped_zmp.controllers.zmp_controller import (
    ZmpControllerParams,
    ZmpHinfController,
    discretize_regulator,
    paper_eq16_regulator,
)
from biped_zmp.paper.equations import SAMPLE_PERIOD_S

T = SAMPLE_PERIOD_S
C16 = paper_eq16_regulator()
WINDOW = 222  # 0.2 s of 0.9 ms samples


def _regulators():
    """Pairs of different orders and dynamics: eq. 16, eq. 16 / 0.507 (the E6 end
    regulator), a PI speed regulator and a second-order lead."""
    return [
        discretize_regulator(60.0 * C16, T),
        discretize_regulator(60.0 * C16 / 0.507, T),
        discretize_regulator(ct.tf([80.0, 30.0], [1.0, 0.0, 0.0]), T),
        discretize_regulator(ct.tf([5.0, 50.0, 20.0], [1.0, 12.0, 40.0, 0.0]), T),
    ]


def test_output_and_first_difference_continue_on_random_states():
    rng = np.random.default_rng(3)
    regs = _regulators()
    for out in regs:
        for inc in regs:
            if inc is out:
                continue
            P, q = transfer_map(out, inc, WINDOW)
            for _ in range(20):
                x_out = rng.normal(size=out.order) * 10.0
                e = float(rng.normal())
                x_in = P @ x_out + q * e
                # A first-order incoming regulator (the PI) can match the output only.
                m = min(EXACT_SAMPLES, inc.order)
                y_out = predicted_outputs(out, x_out, e, m)
                y_in = predicted_outputs(inc, x_in, e, m)
                scale = max(1.0, float(np.max(np.abs(y_out))))
                # Output and first difference, to roundoff of the sizes involved.
                np.testing.assert_allclose(y_in, y_out, rtol=0, atol=1e-8 * scale)
                np.testing.assert_allclose(np.diff(y_in), np.diff(y_out), rtol=0, atol=1e-8 * scale)


def test_with_the_error_slope_output_and_first_difference_continue_on_a_ramp():
    """``e_j = e + j d``: the slope map continues the output and its first difference of an
    error that keeps its last increment (what the feedthroughs' difference makes of d is
    absorbed in the state); its ``P, q`` are the held-error map's (each column its own
    problem); the held-error map misses the first difference by ``(D_out - D_in) d``."""
    rng = np.random.default_rng(11)
    regs = _regulators()
    for out in regs:
        for inc in regs:
            if inc is out or inc.order < EXACT_SAMPLES:
                continue
            P0, q0 = transfer_map(out, inc, WINDOW)
            P, q, p = transfer_map(out, inc, WINDOW, with_slope=True)
            np.testing.assert_array_equal(P, P0)
            np.testing.assert_array_equal(q, q0)
            for _ in range(10):
                x_out = rng.normal(size=out.order) * 10.0
                e, d = float(rng.normal()), float(rng.normal()) * 1e-2
                y_out = predicted_outputs(out, x_out, e, 2, slope=d)
                y_in = predicted_outputs(inc, P @ x_out + q * e + p * d, e, 2, slope=d)
                scale = max(1.0, float(np.max(np.abs(y_out))))
                np.testing.assert_allclose(y_in, y_out, rtol=0, atol=1e-8 * scale)
                held = predicted_outputs(inc, P0 @ x_out + q0 * e, e, 2, slope=d)
                np.testing.assert_allclose(
                    held[1] - y_out[1], (inc.D - out.D) * d, rtol=1e-6, atol=1e-8 * scale
                )


def test_least_squares_solution_equals_an_independent_kkt_solve():
    """min ||F x - r_F||^2 subject to E x = r_E (E: the first two rows of the incoming
    observability matrix) solved from its KKT system; the residual is orthogonal to F on
    the null space of E."""
    rng = np.random.default_rng(5)
    regs = _regulators()
    out, inc = regs[3], regs[0]  # into eq. 16: three free directions past the exact rows
    P, q = transfer_map(out, inc, WINDOW)
    O_in = observability_matrix(inc, WINDOW)
    O_out = observability_matrix(out, WINDOW)
    E, F = O_in[:2], O_in[2:]
    for _ in range(10):
        x_out = rng.normal(size=out.order)
        e = float(rng.normal())
        r = (
            O_out @ x_out
            + (held_error_response(out, WINDOW) - held_error_response(inc, WINDOW)) * e
        )
        n = inc.order
        kkt = np.block([[F.T @ F, E.T], [E, np.zeros((2, 2))]])
        rhs = np.concatenate([F.T @ r[2:], r[:2]])
        want = np.linalg.solve(kkt, rhs)[:n]
        got = P @ x_out + q * e
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-9 * np.max(np.abs(want)))
        residual = O_in @ got - r
        np.testing.assert_allclose(residual[:2], 0.0, atol=1e-9 * np.max(np.abs(r)))
        _, _, vt = np.linalg.svd(E)
        Z = vt[2:].T
        normal = (F @ Z).T @ residual[2:]
        assert np.max(np.abs(normal)) <= 1e-7 * np.linalg.norm(F @ Z) * np.linalg.norm(r)


def _slow_regulator(slow_rad_per_s: float):
    """A speed regulator with a slow pole (the measured-design chain's regulators have one at
    0.02 rad/s): s C(s) with C = 60 eq. 16 x (s + 1) / (s + slow)."""
    return discretize_regulator(60.0 * C16 * ct.tf([1.0, 1.0], [1.0, slow_rad_per_s]), T)


def test_tail_gramian_by_doubling_equals_the_explicit_sum():
    reg = _regulators()[3]
    O = observability_matrix(reg, 40 + 64)
    want = O[40:].T @ O[40:]
    np.testing.assert_allclose(tail_gramian(reg, 40, 64), want, rtol=1e-10, atol=0)
    # 50 samples round up to the next power of two, 64.
    np.testing.assert_allclose(tail_gramian(reg, 40, 50), want, rtol=1e-10, atol=0)


def test_limited_map_continues_output_and_first_difference_and_solves_its_kkt():
    """Under a limit: output and first difference exactly, then min ||F x - r_F||^2 +
    ||C A^j (x - x_trk)||^2 over the tail, checked against its KKT system on explicit rows."""
    rng = np.random.default_rng(7)
    regs = _regulators()
    W, tail = 30, 64
    for out, inc in ((regs[3], regs[0]), (regs[0], _slow_regulator(0.05)), (regs[2], regs[3])):
        P, R, q = limited_transfer_map(out, inc, W, tail)
        O_all = observability_matrix(inc, W + tail)
        E, F, G = O_all[:2], O_all[2:W], O_all[W:]
        n = inc.order
        for _ in range(5):
            x_out = rng.normal(size=out.order) * 10.0
            x_trk = rng.normal(size=n) * 10.0
            e = float(rng.normal())
            got = P @ x_out + R @ x_trk + q * e
            r = predicted_outputs(out, x_out, e, W) - held_error_response(inc, W) * e
            scale = max(1.0, float(np.max(np.abs(r))))
            np.testing.assert_allclose(E @ got, r[:2], rtol=0, atol=1e-8 * scale)
            H = F.T @ F + G.T @ G
            kkt = np.block([[H, E.T], [E, np.zeros((2, 2))]])
            rhs = np.concatenate([F.T @ r[2:] + G.T @ G @ x_trk, r[:2]])
            want = np.linalg.solve(kkt, rhs)[:n]
            np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-8 * np.max(np.abs(want)))


def test_limited_map_keeps_a_tracked_state_that_already_continues_the_outgoing():
    """Into a copy of the outgoing regulator with x_trk = x_out every term is zero at x_out."""
    rng = np.random.default_rng(9)
    reg = _slow_regulator(0.02)
    P, R, q = limited_transfer_map(reg, reg, WINDOW, 4096)
    for _ in range(5):
        x = rng.normal(size=reg.order) * 100.0
        e = float(rng.normal())
        np.testing.assert_allclose(P @ x + R @ x + q * e, x, rtol=1e-6, atol=1e-6 * np.abs(x).max())


def test_limited_map_does_not_carry_the_window_fit_into_slow_modes():
    """A 0.2 s window cannot tell a 0.02 rad/s mode from a constant: the window-only fit
    gives the incoming free response a tail far from the tracked state's (the wind-up that
    ran the designed three-region schedule through the centre); the limited map keeps it
    within a tenth of that (about 1/30 on these draws)."""
    rng = np.random.default_rng(13)
    out, inc = _slow_regulator(0.03), _slow_regulator(0.02)
    P0, q0 = transfer_map(out, inc, WINDOW)
    P, R, q = limited_transfer_map(out, inc, WINDOW, 2**17)
    far = slice(WINDOW, WINDOW + 20000)
    worse = 0
    for _ in range(10):
        x_out = rng.normal(size=out.order) * 100.0
        e = 0.01 * float(rng.normal())
        x_trk = x_out.copy()  # a tracked state close to the outgoing one
        y_trk = predicted_outputs(inc, x_trk, e, WINDOW + 20000)[far]
        y_free = predicted_outputs(inc, P0 @ x_out + q0 * e, e, WINDOW + 20000)[far]
        y_lim = predicted_outputs(inc, P @ x_out + R @ x_trk + q * e, e, WINDOW + 20000)[far]
        dev_free = np.max(np.abs(y_free - y_trk))
        dev_lim = np.max(np.abs(y_lim - y_trk))
        worse += dev_lim >= 0.1 * dev_free
    assert worse == 0


def test_gain_scaled_regulator_is_matched_over_the_whole_window_at_zero_error():
    """End = centre / 0.507 with the same A (its realisation spreads the factor over B and C,
    C_E = c C_C): x_in = x_out / c reproduces every output of the window exactly (a zero
    residual exists), so the least squares must find one."""
    rng = np.random.default_rng(11)
    centre, end = _regulators()[:2]
    np.testing.assert_allclose(end.A, centre.A, rtol=0, atol=1e-12)
    P, _ = transfer_map(centre, end, WINDOW)
    x = rng.normal(size=centre.order)
    c = end.C / centre.C
    np.testing.assert_allclose(c, c[0], rtol=1e-9)
    np.testing.assert_allclose(P @ x, x / c[0], rtol=1e-6, atol=1e-9)
    y_out = predicted_outputs(centre, x, 0.0, WINDOW)
    y_in = predicted_outputs(end, P @ x, 0.0, WINDOW)
    np.testing.assert_allclose(y_in, y_out, rtol=0, atol=1e-8 * np.max(np.abs(y_out)))


# ------------------------------------------------------------------------------ the law
class Stepper:
    def __init__(self, system):
        self.sys = system
        self.ctx = system.CreateDefaultContext()
        self.sys.get_zmp_measured_input_port().FixValue(self.ctx, [0.0])

    def step(self, reference):
        s, c = self.sys, self.ctx
        s.get_zmp_reference_input_port().FixValue(c, [reference])
        c.SetDiscreteState(s.EvalUniquePeriodicDiscreteUpdate(c))
        c.SetTime(c.get_time() + s.params.sample_period_s)
        trunk = s.get_trunk_motor_reference_output_port().Eval(c).copy()
        return trunk, s.get_active_regulator_output_port().Eval(c)[0]


THREE = dict(
    switch_thresholds_motor_rad=(40.0, 100.0),
    switch_hysteresis_bands_motor_rad=(10.0, 20.0),
    speed_limit_motor_rad_per_s=1e5,  # never limited: the transfer alone
)


def _three():
    return [
        60.0 * C16,
        60.0 * C16 / 0.7,
        ct.tf([5.0, 50.0, 20.0], [1.0, 12.0, 40.0, 0.0]),
    ]


def _drive(params, errors):
    st = Stepper(ZmpHinfController(params=params, regulators=_three()))
    rows = [st.step(e) for e in errors]
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def test_at_a_switch_the_speed_continues_the_counterfactual_for_two_samples():
    """Constant error: the error held is the error seen, so the speed at the switch sample
    and at the next one equal the run where the outgoing regulator stays on."""
    errors = np.full(6000, 0.4)
    trunk, active = _drive(ZmpControllerParams(**THREE), errors)
    switches = np.flatnonzero(np.diff(active)) + 1
    assert active[switches].tolist() == [1, 2]
    for k in switches:
        frozen = ZmpControllerParams(**THREE, freeze_region_from_s=(k - 0.25) * T)
        trunk_cf, active_cf = _drive(frozen, errors[: k + 3])
        assert active_cf[k] == active[k - 1]  # the counterfactual stayed
        np.testing.assert_array_equal(trunk[:k, 1], trunk_cf[:k, 1])
        s, s_cf = trunk[k : k + 2, 1], trunk_cf[k : k + 2, 1]
        np.testing.assert_allclose(s, s_cf, rtol=1e-9, atol=1e-9)
        # Without the transfer the second sample differs (what the technique removes).
        none = ZmpControllerParams(**THREE, bumpless_transfer="conditioning")
        trunk_c, _ = _drive(none, errors[: k + 3])
        assert abs(trunk_c[k + 1, 1] - s_cf[1]) > 1e3 * abs(s[1] - s_cf[1]) + 1e-6


def _drive_law(O, errors):
    """The Python law on ``errors`` from rest: (speed, region) after each sample."""
    x, x_next = np.zeros(O.n), np.zeros(O.n)
    g, s, a = O.centre, 0.0, 0
    rows = []
    for j, e in enumerate(errors):
        g, s, a = outer_loop_law(O, j * T, g, s, a, 0.0, float(e), x, x_next)
        x, x_next = x_next, x
        rows.append((s, a))
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def test_on_a_ramp_error_the_speed_continues_the_counterfactual_for_two_samples():
    """An error moving by 1e-4 per sample: with the error's slope in the transfer the speed
    at the switch sample and the next equal the run with the outgoing regulator kept on; the
    held-error transfer (the previous law: p = 0) misses the second by about ``|D_in -
    D_out| 1e-4``."""
    errors = 0.4 + 1e-4 * np.arange(6000)
    regs = [discretize_regulator(c, T) for c in _three()]
    O = outer_loop_constants(regs, ZmpControllerParams(**THREE))
    s, active = _drive_law(O, errors)
    switches = np.flatnonzero(np.diff(active)) + 1
    assert active[switches].tolist() == [1, 2]
    held = O._replace(p=np.zeros_like(O.p))
    s_held, active_held = _drive_law(held, errors[: switches[0] + 3])
    misses = []
    for k in switches:
        s_cf, active_cf = _drive_law(O._replace(freeze_from_s=(k - 0.25) * T), errors[: k + 3])
        assert active_cf[k] == active[k - 1]
        np.testing.assert_array_equal(s[:k], s_cf[:k])
        np.testing.assert_allclose(s[k : k + 2], s_cf[k : k + 2], rtol=1e-9, atol=1e-6)
        misses.append(abs(s[k + 1] - s_cf[k + 1]))
    k = switches[0]
    d_step = abs(regs[1].D - regs[0].D) * 1e-4
    assert active_held[k] == 1
    assert abs(s_held[k + 1] - s[k + 1]) > 0.5 * d_step > 1e3 * misses[0]


def test_the_slope_transfer_misses_the_next_output_by_the_feedthroughs_on_the_second_difference():
    """What E6.bumpless's step criterion allows on top of the set point's own increments: an
    error with a constant second difference c (``e_j = 0.4 + 1e-4 j + c j^2 / 2``) fed to the
    law and to its counterfactual; at the sample after each switch the speed differs by
    ``(D_in - D_out) c``: what the ramp prediction misses, and nothing else."""
    c = 1e-6
    j = np.arange(6000)
    errors = 0.4 + 1e-4 * j + 0.5 * c * j**2
    regs = [discretize_regulator(r, T) for r in _three()]
    O = outer_loop_constants(regs, ZmpControllerParams(**THREE))
    s, active = _drive_law(O, errors)
    switches = np.flatnonzero(np.diff(active)) + 1
    assert active[switches].tolist() == [1, 2]
    for k in switches:
        s_cf, _ = _drive_law(O._replace(freeze_from_s=(k - 0.25) * T), errors[: k + 3])
        miss = (s[k + 1] - s_cf[k + 1]) - (s[k] - s_cf[k])
        want = (regs[active[k]].D - regs[active[k - 1]].D) * c
        np.testing.assert_allclose(miss, want, rtol=1e-4)


def test_a_switch_on_the_first_sample_predicts_no_error_slope():
    """The law's first sample has no previous error: its increment is 0, not the error itself
    (from the zero state every backend starts with).  Started past the first boundary in the
    centre region, the law switches on its first sample (a log's k = 1) under a constant
    error: the incoming state is the held-error map's, and the speed at the switch sample and
    the next equal the run with the outgoing regulator kept on.  Taking the first increment as
    ``e - 0`` predicts a ramp of slope 0.4 per sample and misses the second by about
    ``|D_in - D_out| 0.4``."""
    regs = [discretize_regulator(c, T) for c in _three()]
    O = outer_loop_constants(regs, ZmpControllerParams(**THREE))
    e = 0.4
    g0 = O.centre + O.up[0] + 1.0  # past the first boundary, inside the second

    def drive(consts, samples=3):
        x, x_next = np.zeros(consts.n), np.zeros(consts.n)
        g, s, a = g0, 0.0, 0
        speeds, regions, states = [], [], []
        for j in range(samples):
            g, s, a = outer_loop_law(consts, j * T, g, s, a, 0.0, e, x, x_next)
            x, x_next = x_next, x
            speeds.append(s)
            regions.append(a)
            states.append(x.copy())
        return np.array(speeds), regions, states

    s, regions, states = drive(O)
    assert regions[0] == 1  # switched on the first sample
    s_cf, regions_cf, _ = drive(O._replace(freeze_from_s=0.0))
    assert regions_cf == [0, 0, 0]
    # The incoming state: P x_out + q e at x_out = 0, advanced once.
    P, q = transfer_map(regs[0], regs[1], WINDOW)
    a, b = int(O.offsets[1]), int(O.offsets[2])
    np.testing.assert_allclose(
        states[0][a:b], regs[1].A @ (q * e) + regs[1].B * e, rtol=1e-9, atol=1e-12
    )
    np.testing.assert_allclose(s[:2], s_cf[:2], rtol=1e-9, atol=1e-6)
    # The first increment read as e - 0: what the fix removes.
    ramp = outer_loop_constants(regs, ZmpControllerParams(**THREE))
    x, x_next = np.zeros(ramp.n), np.zeros(ramp.n)
    x[int(ramp.offsets[ramp.k]) + 1] = 1.0  # as if a previous error of 0 had been seen
    g, v, a_ = outer_loop_law(ramp, 0.0, g0, 0.0, 0, 0.0, e, x, x_next)
    assert a_ == 1
    g, v, _ = outer_loop_law(ramp, T, g, v, a_, 0.0, e, x_next, x)
    assert abs(v - s_cf[1]) > 0.5 * abs(regs[1].D - regs[0].D) * e


def _former_law(O_regs, params, g, s, prev, ff, e, x):
    """The two-region law as it was (tracking mode, then x+ = A (x + K dv) + B e for both):
    the reference the ``conditioning`` transfer must reproduce."""
    c, en = O_regs
    n0 = c.order
    xc, xe = x[:n0], x[n0 : n0 + en.order]  # then the law's previous error and its flag
    v = [c.C @ xc + c.D * e, en.C @ xe + en.D * e]
    T_ = params.sample_period_s
    g = min(max(g + T_ * s, params.trunk_min_motor_rad), params.trunk_max_motor_rad)
    d = abs(g - params.trunk_centre_motor_rad)
    active = prev
    if prev == 0 and d > params.switch_to_end_motor_rad:
        active = 1
    elif prev == 1 and d < params.switch_to_centre_motor_rad:
        active = 0
    s_cmd = ff + v[prev]
    s_hi = min((params.trunk_max_motor_rad - g) / T_, params.speed_limit_motor_rad_per_s)
    s_lo = max((params.trunk_min_motor_rad - g) / T_, -params.speed_limit_motor_rad_per_s)
    s_new = min(max(s_cmd, s_lo), s_hi)
    limited = s_new != s_cmd
    v_app = s_new - ff if limited else v[prev]
    dv0 = v_app - v[0] if (active or limited or prev) else 0.0
    dv1 = v_app - v[1] if (not active or limited or not prev) else 0.0
    xn = np.concatenate(
        [c.A @ (xc + c.K * dv0) + c.B * e, en.A @ (xe + en.K * dv1) + en.B * e, [e, 1.0]]
    )
    return g, s_new, active, xn


def test_conditioning_transfer_is_the_former_two_region_law():
    rng = np.random.default_rng(7)
    regs = (
        discretize_regulator(60.0 * C16, T),
        discretize_regulator(ct.tf([80.0, 30.0], [1.0, 0.0, 0.0]), T),
    )
    for _ in range(2000):
        h = rng.uniform(0.0, 40.0)
        params = ZmpControllerParams(
            switch_threshold_motor_rad=rng.uniform(h / 2 + 1.0, 300.0),
            switch_hysteresis_motor_rad=h,
            speed_limit_motor_rad_per_s=250.0,
            bumpless_transfer="conditioning",
        )
        O = outer_loop_constants(regs, params)
        g = rng.uniform(-100.0, 600.0)
        g = min(max(g, params.trunk_min_motor_rad), params.trunk_max_motor_rad)
        s = rng.uniform(-300.0, 300.0)
        prev = int(rng.integers(2))
        ff, e = rng.normal() * 50.0, rng.normal()
        x = rng.normal(size=O.n) * 20.0
        x_next = np.empty_like(x)
        got = outer_loop_law(O, 0.0, g, s, prev, ff, e, x, x_next)
        want = _former_law(regs, params, g, s, prev, ff, e, x)
        assert got[2] == want[2]
        np.testing.assert_allclose(got[:2], want[:2], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(x_next, want[3], rtol=1e-10, atol=1e-8)


def test_freeze_keeps_the_region():
    errors = np.full(4000, 0.4)
    _, active = _drive(ZmpControllerParams(**THREE, freeze_region_from_s=0.0), errors)
    assert np.all(active == 0)


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [
        ("bumpless_transfer", "smooth", "observability"),
        ("bumpless_window_s", 1e-4, "[2 * sample_period_s"),
        ("bumpless_window_s", 11.0, ", 10]"),
        ("freeze_region_from_s", -1.0, ">= 0"),
        ("freeze_region_from_s", float("nan"), ">= 0"),
    ],
)
def test_transfer_parameters_fail_on_one_line(field, value, allowed):
    with pytest.raises(ValueError) as info:
        ZmpControllerParams(**{field: value})
    message = str(info.value)
    assert "\n" not in message and field in message and allowed in message
