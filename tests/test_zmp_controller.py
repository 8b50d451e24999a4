"""Tests of the outer-loop ZMP controller (biped_zmp.controllers.zmp_controller).

Reference regulators: the paper's eq. 16 (``paper_eq16_regulator``, printed numbers) and a
simple PI for the end regulator.  The system is stepped directly with
``EvalUniquePeriodicDiscreteUpdate`` (one call = one 0.9 ms sample) so that the inputs of every
sample are known exactly; one test runs it inside a Simulator diagram with a feedback loop.
"""

from __future__ import annotations

import time

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    LogVectorOutput,
    MatrixGain,
    Sine,
    ZeroOrderHold,
)

from biped_zmp.controllers.zmp_controller import (
    REGULATOR_CENTRE,
    REGULATOR_END,
    ZmpControllerParams,
    ZmpHinfController,
    discretize_regulator,
    paper_eq16_regulator,
    speed_regulator_tf,
)
from biped_zmp.paper.equations import (
    DU_OVER_DE,
    EQ16_GAIN,
    EQ16_POLES,
    EQ16_ZEROS,
    ERROR_SIGN,
    G_P_DEN,
    G_P_NUM,
    SAMPLE_PERIOD_S,
)

T = SAMPLE_PERIOD_S
C16 = paper_eq16_regulator()
#: The eq. 16 speed regulator s * C_red = K_red N_red / D_red (eq. 17).
R16 = ct.zpk(list(EQ16_ZEROS), [p for p in EQ16_POLES if p != 0.0], EQ16_GAIN)
#: Eq. 9's DC gain [normalised ZMP per motor rad].
G_P_DC = G_P_NUM[-1] / G_P_DEN[-1]


def pi_speed(kp=2.0, ki=5.0):
    """PI speed regulator kp + ki/s (error -> speed)."""
    return ct.tf([kp, ki], [1.0, 0.0])


def pi_position(kp=2.0, ki=5.0):
    """The same PI speed regulator written as a position regulator (kp s + ki)/s^2."""
    return ct.tf([kp, ki], [1.0, 0.0, 0.0])


class Stepper:
    """Drive a ZmpHinfController one sample at a time and record its outputs."""

    def __init__(self, system):
        self.sys = system
        self.ctx = system.CreateDefaultContext()
        self.sys.get_zmp_measured_input_port().FixValue(self.ctx, [0.0])
        self.sys.get_zmp_reference_input_port().FixValue(self.ctx, [0.0])

    def step(self, reference=0.0, measured=0.0, ankle=None):
        s, c = self.sys, self.ctx
        s.get_zmp_reference_input_port().FixValue(c, [reference])
        s.get_zmp_measured_input_port().FixValue(c, [measured])
        if ankle is not None:
            s.get_ankle_reference_speed_input_port().FixValue(c, [ankle])
        c.SetDiscreteState(s.EvalUniquePeriodicDiscreteUpdate(c))
        return self.outputs()

    def outputs(self):
        s, c = self.sys, self.ctx
        trunk = s.get_trunk_motor_reference_output_port().Eval(c).copy()
        active = s.get_active_regulator_output_port().Eval(c)[0]
        err = s.get_zmp_error_output_port().Eval(c)[0]
        return trunk, active, err

    def internal(self):
        return self.ctx.get_discrete_state(self.sys.internal_state_index()).get_value().copy()

    def run(self, errors, ankle=None):
        """Apply ``errors`` as zmp_reference (measured 0); return arrays g, s, a, active, e."""
        out = np.zeros((len(errors), 5))
        for k, e in enumerate(errors):
            trunk, active, err = self.step(reference=e, ankle=None if ankle is None else ankle[k])
            out[k, :3] = trunk
            out[k, 3] = active
            out[k, 4] = err
        return out.T


def make(reg_c=C16, reg_e=None, **kw):
    return Stepper(ZmpHinfController(reg_c, reg_e, ZmpControllerParams(**kw)))


# ------------------------------------------------------------------------------------------
# Structure
# ------------------------------------------------------------------------------------------


def test_ports_and_no_feedthrough():
    sys = ZmpHinfController(C16, pi_position())
    assert sys.get_zmp_measured_input_port().get_name() == "zmp"
    assert sys.get_zmp_reference_input_port().get_name() == "zmp_reference"
    assert sys.get_ankle_reference_speed_input_port().get_name() == "ankle_reference_speed"
    assert sys.get_trunk_motor_reference_output_port().get_name() == "trunk_motor_reference"
    assert sys.get_active_regulator_output_port().get_name() == "active_regulator"
    assert sys.get_zmp_error_output_port().get_name() == "zmp_error"
    assert [sys.get_input_port(i).size() for i in range(3)] == [1, 1, 1]
    assert sys.GetOutputPort("trunk_motor_reference").size() == 3
    assert sys.GetOutputPort("active_regulator").size() == 1
    assert sys.GetOutputPort("zmp_error").size() == 1
    assert not sys.HasAnyDirectFeedthrough()
    ctx = sys.CreateDefaultContext()
    assert_allclose(sys.get_trunk_motor_reference_output_port().Eval(ctx), [270.0, 0.0, 0.0])
    attr = sys.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attr.period_sec() == pytest.approx(0.9e-3, rel=0, abs=1e-15)


def test_in_feedback_diagram_with_simulator():
    """No algebraic loop in a loop closed through a feedthrough gain; logs behave."""
    b = DiagramBuilder()
    ctrl = b.AddSystem(
        ZmpHinfController(DU_OVER_DE * C16, None, ZmpControllerParams(error_sign=ERROR_SIGN))
    )
    # Static "plant": ZMP = -1.216e-4 (gamma - 270) + 0.02 (eq. 9's DC gain plus an offset
    # that needs 164 motor rad of trunk, inside the travel).
    gain = b.AddSystem(MatrixGain(np.array([[G_P_DC, 0.0, 0.0]])))
    off = b.AddSystem(ConstantVectorSource([0.02 - G_P_DC * 270.0]))
    add = b.AddSystem(Adder(2, 1))
    ref = b.AddSystem(ConstantVectorSource([0.0]))
    b.Connect(ctrl.get_trunk_motor_reference_output_port(), gain.get_input_port())
    b.Connect(gain.get_output_port(), add.get_input_port(0))
    b.Connect(off.get_output_port(), add.get_input_port(1))
    b.Connect(add.get_output_port(), ctrl.get_zmp_measured_input_port())
    b.Connect(ref.get_output_port(), ctrl.get_zmp_reference_input_port())
    log = LogVectorOutput(ctrl.get_zmp_error_output_port(), b, publish_period=T)
    diagram = b.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(8.0)
    e = log.FindLog(sim.get_context()).data()[0]
    # e = measured - ref starts at 0.02 and is driven to 0 by the integral action (the loop
    # -1.216e-4 * 2740 * (-1) * C_red has closed-loop poles with Re <= -1.35).
    assert e[0] == 0.0 and e[1] == pytest.approx(0.02, abs=1e-12)
    assert abs(e[-1]) < 1e-4 * 0.02


# ------------------------------------------------------------------------------------------
# Discretisation
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_discrete_regulator_matches_continuous(method):
    """Constant error for 2 s: speed output vs control.forced_response of s*C_red (eq. 17).

    ZOH is exact for a held input: agreement to 1e-9 relative.  Tustin's trapezoidal rule
    treats the input as linear between samples, so it sees the step at t = 0 as a ramp over
    [-T, 0]: against that input the continuous response agrees to 1e-3 of the peak speed
    (measured 7.9e-4, at the first samples).  Against the ideal step the difference is that
    half-sample shift: 6.6 % of the peak at t = 0 (Tustin's D_d = -3.77 against D = -4.015),
    decaying with the -100 +- 100j poles, below 1e-3 after 50 ms (measured 5.5e-4).
    """
    e0 = 0.05
    n = int(round(2.0 / T)) + 1
    st = make(C16, discretization=method)
    g, s, a, act, err = st.run(np.full(n, e0))
    t = np.arange(n) * T
    assert_allclose(ct.tf(speed_regulator_tf(C16)).num[0][0], R16.num[0][0], rtol=1e-12)
    scale = np.max(np.abs(s))
    if method == "zoh":
        y = ct.forced_response(R16, t, np.full(n, e0)).outputs
        assert_allclose(s, y, rtol=0, atol=1e-9 * scale)
    else:
        tr = np.concatenate(([-T], t))
        y_ramp = ct.forced_response(R16, tr, np.concatenate(([0.0], np.full(n, e0)))).outputs[1:]
        assert_allclose(s, y_ramp, rtol=0, atol=1e-3 * scale)
        y_step = ct.forced_response(R16, t, np.full(n, e0)).outputs
        assert np.max(np.abs(s - y_step)) < 0.07 * scale
        late = t > 0.05
        assert_allclose(s[late], y_step[late], rtol=0, atol=1e-3 * scale)
    # The position follows the continuous C_red e (eq. 16) within half a sample of speed.
    yp = ct.forced_response(C16, t, np.full(n, e0)).outputs
    assert_allclose(g - 270.0, yp, rtol=0, atol=1.0 * T * scale)


def test_integrator_stays_an_integrator():
    """The pole at 0 is an exact accumulator; a pole near 0 stays stable (method docs)."""
    for method in ("tustin", "zoh"):
        r = discretize_regulator(pi_speed(), T, method, "speed")
        assert r.A.shape == (1, 1) and r.A[0, 0] == 1.0 and r.B[0] == T
        # eq. 16 used (wrongly) as a speed regulator: its pole at 0 is split off exactly.
        r16 = discretize_regulator(C16, T, method, "speed")
        assert r16.A[-1, -1] == 1.0 and np.all(r16.A[-1, :-1] == 0.0)
        # Its gain is eq. 16's residue at s = 0: num(0) / (den(s) / s)(0), from the printed
        # zeros, poles and gain (Caballero et al. 2004, eq. 16), about 3.008.
        num16, den16 = (np.asarray(v[0][0], dtype=float) for v in (C16.num, C16.den))
        assert den16[-1] == 0.0
        assert r16.integrator_gain == pytest.approx(num16[-1] / den16[-2], rel=1e-12)
        # The position-form regulator has no pole at 1: s*C cancels the origin pole exactly.
        rp = discretize_regulator(C16, T, method, "position")
        assert np.max(np.abs(np.linalg.eigvals(rp.A))) < 0.9988
    # A pole near 0 (eq. 15's -0.02) maps to exp(-0.02 T) (to (aT)^3 for Tustin).
    near = ct.tf([1.0, 1.0], [1.0, 0.02, 0.0])  # position form; speed (s+1)/(s+0.02)
    r = discretize_regulator(near, T, "tustin", "position")
    assert_allclose(np.linalg.eigvals(r.A).real, [np.exp(-0.02 * T)], rtol=1e-12)


def test_statespace_input_equals_transfer_function_input():
    a = make(C16)
    b = make(ct.ss(C16))
    errs = 0.02 * np.sin(np.arange(500) * T * 7.0)
    assert_allclose(a.run(errs)[1], b.run(errs)[1], rtol=1e-8, atol=1e-10)


# ------------------------------------------------------------------------------------------
# Integration, feedforward, error sign
# ------------------------------------------------------------------------------------------


def test_position_is_forward_euler_integral_of_speed():
    """gamma_{k+1} = gamma_k + T s_k exactly (documented rule), feedforward included."""
    rng = np.random.default_rng(7)
    n = 3000
    errs = np.cumsum(rng.normal(0, 0.01, n))
    ankle = 20.0 * np.sin(np.arange(n) * T * 3.0)
    st = make(DU_OVER_DE * C16, pi_position(200.0, 100.0), speed_limit_motor_rad_per_s=150.0)
    g, s, a, act, err = st.run(errs, ankle)
    assert_allclose(np.diff(g), T * s[:-1], rtol=0, atol=1e-12)
    assert g[0] == 270.0
    # acceleration = backward difference of the speed (s_{-1} = 0)
    assert_allclose(a, np.diff(np.concatenate(([0.0], s))) / T, rtol=0, atol=1e-9)
    # The run exercised the speed limit.
    assert np.max(np.abs(s)) == pytest.approx(150.0, abs=1e-12)


def test_acceleration_zero_option():
    st = make(C16, acceleration_output="zero")
    g, s, a, act, err = st.run(np.full(100, 0.1))
    assert np.all(a == 0.0) and np.any(s != 0.0)


@pytest.mark.parametrize("k_ff", [1.25, 0.0, -0.7])
def test_feedforward_with_zero_error(k_ff):
    n = 800
    ankle = 30.0 * np.sin(np.arange(n) * T * 5.0) + 3.0
    st = make(C16, pi_position(), k_ff=k_ff)
    g, s, a, act, err = st.run(np.zeros(n), ankle)
    assert_allclose(s, k_ff * ankle, rtol=0, atol=1e-12)
    assert_allclose(g, 270.0 + T * np.concatenate(([0.0], np.cumsum(s[:-1]))), atol=1e-9)
    assert ZmpControllerParams().k_ff == 1.25  # sec. 9, as printed


def test_unconnected_ankle_port_is_zero_feedforward():
    st = make(C16)
    trunk, _, _ = st.step(reference=0.0)
    assert trunk[1] == 0.0


def test_error_sign_flips_output():
    rng = np.random.default_rng(3)
    errs = 0.02 * rng.standard_normal(600)
    ref = make(C16, error_sign=1).run(errs)
    neg = make(C16, error_sign=-1).run(errs)
    assert_allclose(neg[1], -ref[1], rtol=0, atol=1e-12)  # speed
    assert_allclose(neg[0] - 270.0, -(ref[0] - 270.0), atol=1e-9)  # position about the start
    assert_allclose(neg[4], -ref[4], atol=0)  # zmp_error
    # e = error_sign * (reference - measured)
    st = make(C16, error_sign=-1)
    _, _, err = st.step(reference=0.3, measured=0.1)
    assert err == pytest.approx(-0.2, abs=1e-15)


# ------------------------------------------------------------------------------------------
# Anti-windup
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("direction", [+1.0, -1.0])
def test_anti_windup_clamps_and_leaves_immediately(direction):
    """PI speed regulator (integral action): drive to a limit, hold 3 s, reverse."""
    lo, hi = 100.0, 400.0
    st = make(
        pi_speed(20.0, 40.0),
        None,
        regulator_output="speed",
        trunk_min_motor_rad=lo,
        trunk_max_motor_rad=hi,
    )
    limit = hi if direction > 0 else lo
    e0 = direction * 2.0
    g, s, *_ = st.run(np.full(int(6.0 / T), e0))
    k_hit = int(np.argmax(g == limit))
    assert g[k_hit] == limit and k_hit > 0
    assert np.all(g[k_hit:] == limit)  # stays clamped, exactly
    assert np.all(s[k_hit:] == 0.0)  # speed 0 while pushing outward
    assert int(6.0 / T) - k_hit > int(3.0 / T)  # clamped for more than 3 s
    # Internal state conditioned: the regulator's output was matched to the applied 0, so
    # for the next sample it is one integration step, C B e0, away from 0 (not 3 s of wind-up).
    reg = st.sys.regulator_centre
    x = st.internal()[st.sys.regulator_state_slices()[0]]
    assert reg.output(x, e0) == pytest.approx(float(reg.C @ reg.B) * e0, rel=1e-9)
    # Reverse: the speed points inward at the first sample, the position leaves at the next.
    g2, s2, *_ = st.run(np.full(50, -e0))
    assert direction * s2[0] < 0.0
    assert g2[0] == limit and direction * (g2[1] - limit) < 0.0
    # Without conditioning, the integral wound up over 3 s (40 * 2 * 3 = 240 motor rad/s)
    # would hold the speed outward for about 6 s; here the speed after the reversal is
    # C B e0 - 2 D e0 with D = kp + ki T/2 (Tustin), i.e. about -2 kp e0.
    assert s2[0] == pytest.approx(40.0 * T * e0 - 2.0 * (20.0 + 40.0 * T / 2) * e0, rel=1e-9)


def test_anti_windup_position_mode_eq16():
    """Eq. 16 (position form): clamps exactly; after the reversal it leaves within its
    non-minimum-phase transient (the first response to a reversal is outward)."""
    st = make(DU_OVER_DE * C16, None, trunk_min_motor_rad=200.0, trunk_max_motor_rad=340.0)
    g, s, *_ = st.run(np.full(int(2.0 / T), 0.2))
    assert g.max() == 340.0 and g[-1] == 340.0 and np.all(g <= 340.0)
    g2, s2, *_ = st.run(np.full(int(0.5 / T), -0.2))
    k_leave = int(np.argmax(g2 < 340.0))
    assert 0 < k_leave * T < 0.1


def test_speed_limit_and_recovery():
    st = make(
        pi_speed(20.0, 40.0), None, regulator_output="speed", speed_limit_motor_rad_per_s=50.0
    )
    g, s, *_ = st.run(np.full(int(1.0 / T), 5.0))
    assert np.max(np.abs(s)) == 50.0 and s[-1] == 50.0
    g2, s2, *_ = st.run(np.full(5, -5.0))
    assert s2[0] < 0.0  # no wound-up integral keeps it at +50


# ------------------------------------------------------------------------------------------
# Scheduling
# ------------------------------------------------------------------------------------------


def test_switching_hysteresis_and_bumpless():
    p = dict(switch_threshold_motor_rad=60.0, switch_hysteresis_motor_rad=20.0)
    rc, re = 60.0 * C16, pi_position(80.0, 30.0)
    st = make(rc, re, **p)
    up, down = 70.0, 50.0
    rec = []

    def drive(e, until):
        for _ in range(200000):
            x_before = st.internal()
            trunk, act, _ = st.step(reference=e)
            rec.append((trunk[0], trunk[1], act, e, x_before))
            if until(trunk[0], act):
                return
        raise AssertionError("did not reach the target")

    drive(1.0, lambda g, a: a == REGULATOR_END and g - 270.0 > up + 15.0)
    drive(-1.0, lambda g, a: a == REGULATOR_CENTRE and g - 270.0 < down - 15.0)
    g = np.array([r[0] for r in rec])
    s = np.array([r[1] for r in rec])
    act = np.array([r[2] for r in rec])
    d = np.abs(g - 270.0)
    sw = np.flatnonzero(np.diff(act)) + 1
    assert len(sw) == 2
    k1, k2 = sw
    assert act[k1] == REGULATOR_END and act[k2] == REGULATOR_CENTRE
    # Hysteresis: hand over beyond threshold + h/2, back below threshold - h/2.
    assert d[k1] > up and np.all(d[:k1][act[:k1] == 0] <= up)
    assert d[k2] < down and np.all(d[k1:k2] >= down)
    assert np.any((d[k1:k2] < up) & (act[k1:k2] == REGULATOR_END))  # held inside the band
    # Position continuous: |delta gamma| <= speed_limit * T.
    vlim = ZmpControllerParams().speed_limit_motor_rad_per_s
    assert np.max(np.abs(np.diff(g))) <= vlim * T + 1e-12
    # Bumpless speed: at each switch sample the speed is the outgoing regulator's output
    # from its pre-switch state (the error is constant around both switches).
    regs = {0: st.sys.regulator_centre, 1: st.sys.regulator_end}
    sl = st.sys.regulator_state_slices()
    for k in (k1, k2):
        out = int(act[k - 1])
        x_out = rec[k][4][sl[out]]
        assert s[k] == pytest.approx(regs[out].output(x_out, rec[k][3]), rel=1e-12, abs=1e-12)
        jump = abs(s[k] - s[k - 1])
        typical = np.max(np.abs(np.diff(s[k - 20 : k])))
        assert jump <= 2.0 * typical + 1e-9
    # The C->E switch sample equals a run with the centre regulator alone.
    alone = make(rc, None, **p)
    s_alone = alone.run(np.array([r[3] for r in rec[: k1 + 1]]))[1]
    assert_allclose(s[: k1 + 1], s_alone, rtol=1e-12, atol=1e-12)


def test_initial_region_and_set_initial_state():
    p = ZmpControllerParams(initial_trunk_motor_rad=500.0)
    sys = ZmpHinfController(C16, pi_position(), p)
    ctx = sys.CreateDefaultContext()
    assert sys.get_active_regulator_output_port().Eval(ctx)[0] == REGULATOR_END
    sys.set_initial_state(ctx, 280.0)
    assert sys.get_active_regulator_output_port().Eval(ctx)[0] == REGULATOR_CENTRE
    assert_allclose(sys.get_trunk_motor_reference_output_port().Eval(ctx), [280.0, 0, 0])
    with pytest.raises(ValueError, match="trunk_motor_rad"):
        sys.set_initial_state(ctx, 9999.0)
    # Without an end regulator there is no scheduling.
    sys1 = ZmpHinfController(C16, None, p)
    assert sys1.get_active_regulator_output_port().Eval(sys1.CreateDefaultContext())[0] == 0


# ------------------------------------------------------------------------------------------
# Open loop
# ------------------------------------------------------------------------------------------


def test_open_loop_holds_set_point():
    sys = ZmpHinfController.open_loop(ZmpControllerParams(initial_trunk_motor_rad=300.0))
    st = Stepper(sys)
    for _ in range(50):
        trunk, act, err = st.step(reference=0.1, measured=0.3, ankle=10.0)
        assert_allclose(trunk, [300.0, 0.0, 0.0], atol=0)
        assert err == pytest.approx(-0.2, abs=1e-15)
    # regulators may be given too: still held
    st2 = make(C16, zmp_loop_enabled=False)
    g, s, *_ = st2.run(np.full(20, 0.5))
    assert np.all(g == 270.0) and np.all(s == 0.0)


# ------------------------------------------------------------------------------------------
# Validation
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "field,value",
    [
        ("sample_period_s", 0.0),
        ("sample_period_s", -1e-3),
        ("sample_period_s", float("nan")),
        ("error_sign", 0),
        ("error_sign", 2),
        ("error_sign", True),
        ("k_ff", float("inf")),
        ("regulator_output", "torque"),
        ("discretization", "euler"),
        ("acceleration_output", "filtered"),
        ("trunk_max_motor_rad", -200.0),
        ("trunk_centre_motor_rad", 1000.0),
        ("initial_trunk_motor_rad", 700.0),
        ("switch_threshold_motor_rad", 0.0),
        ("switch_hysteresis_motor_rad", -1.0),
        ("switch_hysteresis_motor_rad", 300.0),
        ("speed_limit_motor_rad_per_s", 0.0),
        ("zmp_loop_enabled", "yes"),
    ],
)
def test_bad_params_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ZmpControllerParams(**{field: value})


def test_params_load_from_yaml():
    p = yaml_load_typed(
        schema=ZmpControllerParams, data="error_sign: -1\nk_ff: 1.0\nregulator_output: speed\n"
    )
    assert (p.error_sign, p.k_ff, p.regulator_output) == (-1, 1.0, "speed")
    bad = yaml_load_typed(schema=ZmpControllerParams, data="sample_period_s: -0.001\n")
    with pytest.raises(ValueError, match="sample_period_s"):
        ZmpHinfController(C16, None, bad)


def test_params_validate_after_mutation():
    p = ZmpControllerParams()
    p.sample_period_s = -1.0
    with pytest.raises(ValueError, match="sample_period_s"):
        ZmpHinfController(C16, None, p)


@pytest.mark.parametrize(
    "bad,why",
    [
        (ct.tf([[[1.0], [1.0]]], [[[1.0, 1.0], [1.0, 2.0]]]), "SISO"),
        (ct.tf([1.0], [1.0, 0.5], 0.01), "continuous"),
        (ct.tf([1.0, 0.0, 0.0], [1.0, 1.0]), "proper"),
        (ct.tf([1.0, 2.0], [1.0, 1.0]), "strictly proper"),  # biproper in position mode
        (np.array([1.0]), "TransferFunction"),
        (ct.tf([1.0], [1.0, 0.0, 0.0, 0.0]), "pole at the origin"),  # R = 1/s^2
    ],
)
def test_bad_controllers_raise(bad, why):
    with pytest.raises(ValueError, match="regulator_end") as info:
        ZmpHinfController(C16, bad)
    assert why in str(info.value)


def test_loop_enabled_needs_a_regulator():
    with pytest.raises(ValueError, match="regulator_centre"):
        ZmpHinfController(None)


# ------------------------------------------------------------------------------------------
# Cost
# ------------------------------------------------------------------------------------------


def test_per_step_cost(capsys):
    """Time 10k updates (direct) and 10k samples in a Simulator; report; loose bound.

    Measured with pydrake 1.51 (regulators of order 5 and 1): the update callback about 17 us,
    one sample in a Simulator about 24 us (a C++ ``ZeroOrderHold`` alone: 1-2 us), i.e. under
    3 % of real time at 0.9 ms.  Most of it is pybind calls (three input ``Eval``, state reads
    and writes, about 1 us each); the regulator algebra is two small ``np.dot`` calls into
    preallocated buffers.
    """
    st = make(DU_OVER_DE * C16, pi_position(200.0, 100.0), error_sign=ERROR_SIGN)
    sys, ctx = st.sys, st.ctx
    sys.get_ankle_reference_speed_input_port().FixValue(ctx, [1.0])
    sys.get_zmp_reference_input_port().FixValue(ctx, [0.01])
    n = 10000
    t0 = time.perf_counter()
    for _ in range(n):
        ctx.SetDiscreteState(sys.EvalUniquePeriodicDiscreteUpdate(ctx))
    direct_us = (time.perf_counter() - t0) / n * 1e6

    b = DiagramBuilder()
    c = b.AddSystem(
        ZmpHinfController(
            DU_OVER_DE * C16, pi_position(200.0, 100.0), ZmpControllerParams(error_sign=ERROR_SIGN)
        )
    )
    src = b.AddSystem(Sine(0.01, 2.0, 0.0, 1, True))
    zero = b.AddSystem(ConstantVectorSource([0.0]))
    b.Connect(src.get_output_port(0), c.get_zmp_measured_input_port())
    b.Connect(zero.get_output_port(), c.get_zmp_reference_input_port())
    b.Connect(zero.get_output_port(), c.get_ankle_reference_speed_input_port())
    d = b.Build()
    sim = Simulator(d)
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(n * T)
    sim_us = (time.perf_counter() - t0) / n * 1e6

    b2 = DiagramBuilder()
    b2.AddSystem(Sine(0.01, 2.0, 0.0, 1, True))
    z = b2.AddSystem(ZeroOrderHold(T, 1))
    s2 = b2.AddSystem(Sine(0.01, 2.0, 0.0, 1, True))
    b2.Connect(s2.get_output_port(0), z.get_input_port())
    sim2 = Simulator(b2.Build())
    sim2.Initialize()
    t0 = time.perf_counter()
    sim2.AdvanceTo(n * T)
    base_us = (time.perf_counter() - t0) / n * 1e6
    with capsys.disabled():
        print(
            f"\nZmpHinfController per-step cost: direct update {direct_us:.1f} us; "
            f"in a Simulator {sim_us:.1f} us/sample (C++ ZOH baseline {base_us:.1f} us)"
        )
    assert direct_us < 500.0 and sim_us < 500.0
