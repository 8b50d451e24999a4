"""Sliding-mode inner loop (eqs. 4-8) and the motor-space plant (eq. 3)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.analysis import Simulator

from biped_zmp.controllers.inner_loop import (
    DEFAULT_VOLTAGE_LIMIT_V,
    SlidingModeController,
    SlidingModeController_,
    SlidingModeGains,
    build_inner_loop_study,
    sampled_loop,
    tracking_metrics,
)
from biped_zmp.model.motor_space_plant import MotorSpacePlant
from biped_zmp.paper.estimated_model import EstimatedMotorModel

MODEL = EstimatedMotorModel()


def hand_control(r, x, gains, model=MODEL):
    """Eqs. 4-8 with the sec. 8 values, written out with numpy matrices."""
    r = np.asarray(r, dtype=float)
    x = np.asarray(x, dtype=float)
    gr, grd, grdd = r[:2], r[2:4], r[4:6]
    u_hat = (
        model.inertia_matrix(gr) @ grdd
        + model.damping_matrix() @ grd
        + model.quadratic_matrix(gr) @ grd**2
        + model.gravity_vector(gr)
    )
    e, ed = x[:2] - gr, x[2:] - grd
    phi = np.array(gains.lam) * e + ed
    v = np.array([p / abs(p) if abs(p) >= sa else p / sa for p, sa in zip(phi, gains.s_a)])
    E = np.diag(gains.e_rk)
    u = u_hat - E @ np.diag(gains.k_l) @ phi - E @ np.diag(gains.k_s) @ v
    return np.clip(u, -gains.voltage_limit_V, gains.voltage_limit_V), phi


def one_update(controller, r, x):
    ctx = controller.CreateDefaultContext()
    controller.get_motor_reference_input_port().FixValue(ctx, np.asarray(r))
    controller.get_motor_state_input_port().FixValue(ctx, np.asarray(x))
    d = controller.EvalUniquePeriodicDiscreteUpdate(ctx)
    return d.get_vector(0).CopyToVector(), d.get_vector(1).CopyToVector()


# ------------------------------------------------------------------------ structure
def test_ports_and_no_feedthrough():
    c = SlidingModeController()
    assert c.get_motor_reference_input_port().get_name() == "motor_reference"
    assert c.get_motor_reference_input_port().size() == 6
    assert c.get_motor_state_input_port().get_name() == "motor_state"
    assert c.get_motor_state_input_port().size() == 4
    assert c.get_motor_voltage_output_port().get_name() == "motor_voltage_V"
    assert c.get_motor_voltage_output_port().size() == 2
    assert c.get_sliding_variables_output_port().get_name() == "sliding_variables"
    assert c.get_sliding_variables_output_port().size() == 2
    assert not c.HasAnyDirectFeedthrough()
    assert c.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == 0.9e-3
    p = MotorSpacePlant()
    assert p.get_motor_voltage_input_port().get_name() == "motor_voltage_V"
    assert p.get_motor_state_output_port().get_name() == "motor_state"
    assert p.get_motor_state_output_port().size() == 4
    assert not p.HasAnyDirectFeedthrough()


def test_default_gains_are_printed_values():
    g = SlidingModeGains()
    assert g.e_rk == (0.22, 0.22) and g.k_l == (37.5, 22.5) and g.k_s == (10.0, 10.0)
    assert g.s_a == (20.0, 20.0) and g.lam == (15.0, 25.0) and g.sample_period_s == 0.9e-3
    assert g.voltage_limit_V == DEFAULT_VOLTAGE_LIMIT_V == 12.0


# --------------------------------------------------------------------- the control law
@pytest.mark.parametrize(
    "r, x",
    [
        # inside the boundary layer, unsaturated: phi = (0.2, -0.4)
        ((60.0, 300.0, 2.0, -30.0, 0.5, -4.0), (60.01, 299.98, 2.05, -29.9)),
        # outside the boundary layer on joint 1 (phi_1 = 30), inside on joint 2
        ((50.0, 270.0, 0.0, 40.0, 0.0, 0.0), (50.0, 270.0, 30.0, 40.5)),
        # off centre, mixed
        ((250.0, 70.0, -10.0, 10.0, 3.0, -3.0), (250.1, 69.95, -12.0, 11.0)),
    ],
)
def test_discrete_update_matches_hand_computation(r, x):
    gains = SlidingModeGains(voltage_limit_V=math.inf)
    u, phi = one_update(SlidingModeController(gains=gains), r, x)
    u_hand, phi_hand = hand_control(r, x, gains)
    assert_allclose(phi, phi_hand, rtol=1e-12, atol=1e-12)
    assert_allclose(u, u_hand, rtol=1e-12, atol=1e-12)


def test_first_case_by_hand_numbers():
    # r = (60, 300, 2, -30, 0.5, -4), x = (60.01, 299.98, 2.05, -29.9):
    # phi = (15*0.01 + 0.05, 25*(-0.02) + 0.1) = (0.2, -0.4);
    # U_n = -0.22*37.5*phi - 0.22*10*phi/20 = (-1.672, +2.024) V.
    gains = SlidingModeGains(voltage_limit_V=math.inf)
    r = (60.0, 300.0, 2.0, -30.0, 0.5, -4.0)
    x = (60.01, 299.98, 2.05, -29.9)
    u, phi = one_update(SlidingModeController(gains=gains), r, x)
    assert_allclose(phi, [0.2, -0.4], atol=1e-10)
    u_hat, _ = hand_control(r, r[:4], gains)  # zero error: U = U_hat
    assert_allclose(u - u_hat, [-1.672, 2.024], atol=1e-10)


def test_output_is_saturated():
    c = SlidingModeController()  # 12 V
    r = (50.0, 270.0, 0.0, 0.0, 0.0, 0.0)
    u, phi = one_update(c, r, (52.0, 265.0, 0.0, 0.0))  # phi = (30, -125): U far beyond 12 V
    assert_allclose(u, [-12.0, 12.0], atol=0)
    assert_allclose(phi, [30.0, -125.0], atol=1e-12)
    u_big, _ = hand_control(r, (52.0, 265.0, 0.0, 0.0), SlidingModeGains(voltage_limit_V=math.inf))
    assert abs(u_big[0]) > 12 and abs(u_big[1]) > 12


def test_output_held_between_samples():
    c = SlidingModeController(gains=SlidingModeGains(voltage_limit_V=math.inf))
    sim = Simulator(c)
    ctx = sim.get_mutable_context()
    r = np.array([60.0, 300.0, 2.0, -30.0, 0.5, -4.0])
    x1 = np.array([60.01, 299.98, 2.05, -29.9])
    x2 = np.array([60.0, 300.0, 2.0, -30.0])
    c.get_motor_reference_input_port().FixValue(ctx, r)
    c.get_motor_state_input_port().FixValue(ctx, x1)
    out = c.get_motor_voltage_output_port()
    assert_allclose(out.Eval(ctx), [0.0, 0.0])  # before the first sample
    sim.AdvanceTo(0.4e-3)  # the sample at t = 0 has been taken
    u0 = out.Eval(ctx).copy()
    assert_allclose(u0, hand_control(r, x1, c.gains)[0], rtol=1e-12)
    c.get_motor_state_input_port().FixValue(ctx, x2)  # new measurement, same sample period
    sim.AdvanceTo(0.89e-3)
    assert_allclose(out.Eval(ctx), u0, rtol=0)  # held
    sim.AdvanceTo(0.91e-3)  # next sample at 0.9 ms
    assert_allclose(out.Eval(ctx), hand_control(r, x2, c.gains)[0], rtol=1e-12)


# ----------------------------------------------------------------- scalar conversion
def test_controller_to_autodiff_gradient():
    gains = SlidingModeGains(voltage_limit_V=math.inf)
    c_ad = SlidingModeController(gains=gains).ToAutoDiffXd()
    assert isinstance(c_ad, SlidingModeController_[AutoDiffXd])
    assert c_ad.gains == gains and c_ad.model == MODEL
    r = np.array([60.0, 300.0, 2.0, -30.0, 0.5, -4.0])
    x = np.array([60.01, 299.98, 2.05, -29.9])
    ctx = c_ad.CreateDefaultContext()
    c_ad.get_motor_reference_input_port().FixValue(ctx, np.array([AutoDiffXd(v) for v in r]))
    c_ad.get_motor_state_input_port().FixValue(ctx, InitializeAutoDiff(x).ravel())
    d = c_ad.EvalUniquePeriodicDiscreteUpdate(ctx)
    u = d.get_vector(0).CopyToVector()
    # Inside the boundary layer: dU_i/dgamma_i = -(E k_l + E k_s/s_a) lambda_i,
    # dU_i/dgamma_i_dot = -(E k_l + E k_s/s_a).
    kv = gains.linear_speed_gain_V_s_per_rad()
    expected = np.zeros((2, 4))
    for i in range(2):
        expected[i, i] = -kv[i] * gains.lam[i]
        expected[i, 2 + i] = -kv[i]
    assert_allclose(ExtractGradient(u), expected, rtol=1e-12)
    assert_allclose(ExtractValue(u).ravel(), hand_control(r, x, gains)[0], rtol=1e-12)


def test_plant_to_autodiff_matches_finite_differences():
    p = MotorSpacePlant(voltage_limit_V=12.0)
    p_ad = p.ToAutoDiffXd()
    assert p_ad.voltage_limit_V == 12.0 and p_ad.model == p.model
    x0 = np.array([180.0, 390.0, 20.0, -15.0])
    u0 = np.array([1.0, -2.0])
    ctx = p_ad.CreateDefaultContext()
    ctx.SetContinuousState(InitializeAutoDiff(x0).ravel())
    p_ad.get_motor_voltage_input_port().FixValue(ctx, np.array([AutoDiffXd(v) for v in u0]))
    xdot = p_ad.EvalTimeDerivatives(ctx).CopyToVector()
    jac = ExtractGradient(xdot)

    def f(x):
        c = p.CreateDefaultContext()
        c.SetContinuousState(x)
        p.get_motor_voltage_input_port().FixValue(c, u0)
        return p.EvalTimeDerivatives(c).CopyToVector()

    h = 1e-5
    fd = np.column_stack([(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(4)])
    assert_allclose(jac, fd, rtol=1e-5, atol=1e-6)


def test_study_diagram_converts():
    study = build_inner_loop_study()
    assert study.diagram.ToAutoDiffXd() is not None


# ------------------------------------------------------------------------- the plant
def test_plant_derivatives_are_eq3_with_saturation():
    p = MotorSpacePlant(voltage_limit_V=12.0)
    x = np.array([250.0, 70.0, 30.0, -40.0])
    ctx = p.CreateDefaultContext()
    ctx.SetContinuousState(x)
    g, gd = x[:2], x[2:]
    for u_in, u_eff in (((3.0, -4.0), (3.0, -4.0)), ((100.0, -30.0), (12.0, -12.0))):
        p.get_motor_voltage_input_port().FixValue(ctx, np.array(u_in))
        rhs = (
            np.array(u_eff)
            - MODEL.damping_matrix() @ gd
            - MODEL.quadratic_matrix(g) @ gd**2
            - MODEL.gravity_vector(g)
        )
        expected = np.concatenate([gd, np.linalg.solve(MODEL.inertia_matrix(g), rhs)])
        assert_allclose(p.EvalTimeDerivatives(ctx).CopyToVector(), expected, rtol=1e-12)


def test_plant_default_state_is_centre_at_rest():
    ctx = MotorSpacePlant().CreateDefaultContext()
    assert_allclose(ctx.get_continuous_state_vector().CopyToVector(), [50, 270, 0, 0])


# ------------------------------------------------------------------- the 0.9 ms loop
def test_linear_sampled_loop_diverges_at_printed_values():
    # analysis/inner_loop_sampling.py: spectral radius 11.89, critical inertia factor 6.58.
    assert_allclose(sampled_loop().spectral_radius, 11.886, rtol=1e-3)
    assert sampled_loop(plant_model=MODEL.scaled_inertia(6.0)).spectral_radius > 1.0
    assert sampled_loop(plant_model=MODEL.scaled_inertia(7.0)).spectral_radius < 1.0


def test_unsaturated_loop_diverges():
    study = build_inner_loop_study(gains=SlidingModeGains(voltage_limit_V=math.inf))
    with np.errstate(all="ignore"):
        sim = study.simulate(10 * 0.9e-3)
    logs = study.logs(sim)
    assert np.nanmax(np.abs(logs["x"][2:] - logs["r"][2:4])) > 1e6  # rad/s, after 10 samples


@pytest.fixture(scope="module")
def tracking_run():
    """Trunk 270 + 50 sin(t) motor rad, ankle held at 50; plant = the printed model with the
    chosen 12 V amplifier limit; one period of the sinusoid."""
    gains = SlidingModeGains()
    study = build_inner_loop_study(
        gains=gains, amplitude_rad=(0.0, 50.0), frequency_rad_per_s=(1.0, 1.0)
    )
    sim = study.simulate(2 * math.pi)
    logs = study.logs(sim)
    return (
        gains,
        logs,
        tracking_metrics(
            logs,
            t_start_s=1.0,
            boundary_layer_rad_per_s=gains.s_a,
            voltage_limit_V=gains.voltage_limit_V,
        ),
    )


def test_tracks_trunk_sinusoid(tracking_run):
    gains, logs, met = tracking_run
    # RMS trunk error below 2 % of the 50-motor-rad amplitude after the first second
    # (measured 0.32 %, 0.16 motor rad).
    assert met["rms_e"][1] < 0.02 * 50.0
    assert met["max_abs_e"][1] < 0.02 * 50.0
    assert met["max_abs_e"][0] < 1.0  # ankle held within a motor rad (0.6 measured)


def test_commands_within_limit_and_chattering(tracking_run):
    gains, logs, met = tracking_run
    assert np.max(np.abs(logs["u"])) <= gains.voltage_limit_V
    # The loop is a saturated quasi-sliding band: the held voltage is at +-U_max on most
    # samples (97 % ankle, 81 % trunk measured).
    assert met["frac_saturated"][0] > 0.9 and met["frac_saturated"][1] > 0.6


def test_sliding_variables_band(tracking_run):
    gains, logs, met = tracking_run
    # What is true at 12 V (analysis table): the trunk stays inside the boundary layer
    # (max |phi_2| 15.6 < 20); the ankle's band touches it: |phi_1| > 20 on 6 % of samples,
    # at most 21.6 = 1.08 s_a.
    assert met["max_abs_phi"][1] < gains.s_a[1]
    assert met["max_abs_phi"][0] < 1.15 * gains.s_a[0]
    assert met["frac_phi_outside"][0] < 0.10


# --------------------------------------------------------------------- bad arguments
@pytest.mark.parametrize(
    "field, value",
    [
        ("sample_period_s", 0.0),
        ("sample_period_s", float("inf")),
        ("k_l", (37.5, -1.0)),
        ("k_s", (10.0,)),
        ("e_rk", (0.22, float("nan"))),
        ("s_a", (0.0, 20.0)),
        ("lam", (15.0, 25.0, 1.0)),
        ("voltage_limit_V", 0.0),
        ("voltage_limit_V", float("nan")),
    ],
)
def test_bad_gains_name_the_field(field, value):
    with pytest.raises(ValueError, match=f"SlidingModeGains.{field}"):
        SlidingModeGains(**{field: value})


def test_bad_plant_arguments_name_the_field():
    with pytest.raises(ValueError, match="MotorSpacePlant.voltage_limit_V"):
        MotorSpacePlant(voltage_limit_V=-1.0)
    with pytest.raises(ValueError, match="MotorSpacePlant.initial_state"):
        MotorSpacePlant(initial_state=(1.0, 2.0))
    with pytest.raises(ValueError, match="MotorSpacePlant.model"):
        MotorSpacePlant(model=object())
    with pytest.raises(ValueError, match="SlidingModeController.gains"):
        SlidingModeController(gains={"k_l": 1.0})


def test_logged_sliding_variables_are_eq8_one_sample_back(tracking_run):
    # InnerLoopStudy.logs: phi logged at t_k was computed from the state sampled at t_(k-1).
    gains, logs, _ = tracking_run
    x, r, phi = logs["x"], logs["r"], logs["phi"]
    lam = np.array(gains.lam)[:, None]
    expected = lam * (x[:2] - r[:2]) + (x[2:] - r[2:4])
    assert_allclose(phi[:, 1:], expected[:, :-1], rtol=1e-12, atol=1e-9)
