"""Linearization of the true prototype and its calibration against eqs. 9-10 (Caballero et al.
2004, sec. 7)."""

import math

import control as ct
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from biped_zmp.controllers.inner_loop import SlidingModeController
from biped_zmp.design import hinf
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import BipedPlant
from biped_zmp.paper import equations as pm
from biped_zmp.paper.equations import ERROR_SIGN as PAPER_ERROR_SIGN
from biped_zmp.pipeline.frequency import calibration_metrics
from biped_zmp.sysid.linearize import (
    MixedStateError,
    OperatingPoint,
    build_open_loop_diagram,
    central_difference_linearization,
    check_linearizable,
    drake_linearize,
    eliminate_motor_states,
    linearize_along_travel,
    linearize_prototype,
)
from biped_zmp.sysid.loop_functions import discrete_outer_loop_controller, loop_transfer_functions


@pytest.fixture(scope="module")
def centre():
    return linearize_prototype()


def _resp(sys, w):
    return np.asarray(ct.frequency_response(sys, np.atleast_1d(w)).complex).reshape(-1)


@pytest.mark.parametrize("trunk", [270.0, 400.0])
def test_drake_linearize_equals_central_differences(trunk):
    """Drake's Linearize of plant + estimator = central differences of the same diagram,
    1e-6 relative (each matrix row against its largest entry; the rows mix motor
    accelerations ~1e6 with filter states ~1e2)."""
    ol = build_open_loop_diagram(OperatingPoint(50.0, trunk))
    outputs = ["zmp", "true_zmp", "motor_state"]
    lin = drake_linearize(ol.diagram, ol.context, "motor_voltage_V", outputs)
    fd = central_difference_linearization(ol.diagram, ol.context, "motor_voltage_V", outputs)
    for name, drake_m, fd_m in zip("ABCD", (lin.A, lin.B, lin.C, lin.D), fd):
        scale = np.abs(drake_m).max(axis=1, keepdims=True)
        scale = np.where(scale > 0, scale, 1.0)
        rel = np.abs(fd_m - drake_m) / scale
        assert rel.max() < 1e-6, (name, rel.max())
        # and the matrix as a whole
        assert np.linalg.norm(fd_m - drake_m) <= 1e-6 * max(np.linalg.norm(drake_m), 1e-300)


def test_signal_names_and_sizes(centre):
    vm = centre.voltage_model
    assert vm.input_labels == ["motor_voltage_V[0]", "motor_voltage_V[1]"]
    assert vm.output_labels[:2] == ["zmp", "true_zmp"]
    assert vm.nstates == 17
    assert vm.state_labels[:8] == [
        "gamma1",
        "gamma2",
        "q1",
        "q2",
        "gamma1_dot",
        "gamma2_dot",
        "q1_dot",
        "q2_dot",
    ]
    assert centre.servo_model.input_labels == ["ankle_motor_angle", "trunk_motor_angle"]
    assert centre.trunk_to_zmp.input_labels == ["trunk_motor_angle"]
    assert centre.trunk_to_zmp.output_labels == ["zmp"]
    assert centre.trunk_to_zmp.nstates == 13
    # Minimal: filter (4) + trunk structural mode (2) + ankle mode (2).
    assert centre.minimal_trunk_to_zmp().nstates == 8


def _plant_smc_diagram():
    b = DiagramBuilder()
    plant = b.AddSystem(BipedPlant(PrototypeParams()))
    smc = b.AddSystem(SlidingModeController())
    b.Connect(plant.GetOutputPort("motor_state"), smc.GetInputPort("motor_state"))
    b.Connect(smc.GetOutputPort("motor_voltage_V"), plant.get_motor_voltage_input_port())
    for port, n in (
        (plant.get_platform_motion_input_port(), 3),
        (plant.get_foot_loads_input_port(), 4),
        (smc.GetInputPort("motor_reference"), 6),
    ):
        src = b.AddSystem(ConstantVectorSource(np.zeros(n)))
        b.Connect(src.get_output_port(), port)
    b.ExportOutput(plant.GetOutputPort("true_zmp"), "true_zmp")
    return b.Build()


def test_mixed_continuous_discrete_diagram_is_refused_not_aborted():
    """Drake's Linearize would abort the process: the check must raise first."""
    d = _plant_smc_diagram()
    ctx = d.CreateDefaultContext()
    with pytest.raises(MixedStateError, match="continuous.*discrete|discrete state"):
        check_linearizable(d, ctx)
    with pytest.raises(MixedStateError) as err:
        drake_linearize(d, ctx, None, ["true_zmp"])
    assert "sliding" in str(err.value).lower() or "SlidingMode" in str(err.value)
    assert isinstance(err.value, ValueError)


def test_servo_elimination_is_exact(centre):
    """Ideal-servo model = C_r (sI - A_rr)^-1 (A_rg + s A_rv) + C_g evaluated directly."""
    vm = centre.voltage_model
    idx = centre.open_loop.motor_state_indices
    ang, rate = [idx["gamma1"], idx["gamma2"]], [idx["gamma1_dot"], idx["gamma2_dot"]]
    rest = [i for i in range(vm.nstates) if i not in ang + rate]
    A, C = vm.A, vm.C[:1]
    for w in (0.3, 3.0, 26.0, 100.0):
        s = 1j * w
        resolvent = np.linalg.inv(s * np.eye(len(rest)) - A[np.ix_(rest, rest)])
        direct = (
            C[:, rest] @ resolvent @ (A[np.ix_(rest, ang)] + s * A[np.ix_(rest, rate)]) + C[:, ang]
        )
        model = np.asarray(centre.servo_model(s)).reshape(1, 2)
        np.testing.assert_allclose(model, direct, rtol=1e-9)


def test_servo_model_matches_stiff_pd_servo(centre):
    """The exact elimination agrees with closing a very stiff PD position loop on both motors
    (critically damped, 2e4 rad/s) within 1 % up to 30 rad/s; a ~500 rad/s PD would add a
    few per cent of servo lag at 30 rad/s."""
    vm = centre.voltage_model
    accel_per_volt = vm.B[4, 0]  # gamma1_ddot per volt (k_t / (R J_m))
    wn = 2e4
    kp, kd = wn**2 / accel_per_volt, 2 * wn / accel_per_volt
    C_ms = vm.C[2:6]  # motor_state outputs
    K = np.hstack([-kp * np.eye(2), -kd * np.eye(2)])
    Acl = vm.A + vm.B @ K @ C_ms
    Bcl = vm.B @ (kp * np.eye(2))
    cl = ct.ss(Acl, Bcl[:, 1:2], vm.C[:1], 0)
    w = np.logspace(-1, math.log10(30), 30)
    np.testing.assert_allclose(_resp(cl, w), _resp(centre.trunk_to_zmp, w), rtol=1e-2)


def test_true_zmp_has_no_proper_servo_model(centre):
    vm = centre.voltage_model
    idx = centre.open_loop.motor_state_indices
    with pytest.raises(ValueError, match="improper|gamma_dot"):
        eliminate_motor_states(
            vm,
            [idx["gamma1"], idx["gamma2"]],
            [idx["gamma1_dot"], idx["gamma2_dot"]],
            outputs=["true_zmp"],
        )


def test_loop_functions_convention_matches_hinf(centre):
    """L = PAPER_ERROR_SIGN * G C; S + T = 1; same T as hinf.closed_loop_maps."""
    c = hinf.unscaled_controller(pm.controller_eq16())
    loops = loop_transfer_functions(pm.plant_gp(), c, error_sign=PAPER_ERROR_SIGN)
    assert loops.stable
    w = np.logspace(-1, 2, 40)
    g, cc = _resp(pm.plant_gp(), w), _resp(c, w)
    np.testing.assert_allclose(_resp(loops.L, w), -g * cc, rtol=1e-8)
    np.testing.assert_allclose(_resp(loops.S, w) + _resp(loops.T, w), 1.0, atol=1e-8)
    _, t_ref, ks_ref = hinf.closed_loop_maps(pm.plant_gp(), c)
    np.testing.assert_allclose(_resp(loops.T, w), _resp(t_ref, w), rtol=1e-7)
    np.testing.assert_allclose(np.abs(_resp(loops.CS, w)), np.abs(_resp(ks_ref, w)), rtol=1e-7)
    # The other sign is unstable (the reading of hinf.py).
    assert not loop_transfer_functions(pm.plant_gp(), c, error_sign=+1).stable


def test_discrete_loop_on_linearized_prototype(centre):
    """Discrete outer loop (Tustin speed regulator, Euler position, one-sample pipeline delay)
    on the ZOH-sampled linearization: stable, margins within a few per cent of continuous."""
    c = hinf.unscaled_controller(pm.controller_eq16())
    g = centre.minimal_trunk_to_zmp()
    cont = loop_transfer_functions(g, c)
    disc = loop_transfer_functions(g, discrete_outer_loop_controller(c, 0.9e-3))
    assert cont.stable and disc.stable
    mc, md = cont.margins(), disc.margins()
    assert md["gain_crossover_rad_s"] == pytest.approx(mc["gain_crossover_rad_s"], rel=0.02)
    assert md["phase_margin_deg"] == pytest.approx(mc["phase_margin_deg"], abs=2.0)
    assert md["gain_margin"] == pytest.approx(mc["gain_margin"], rel=0.05)


def test_calibration_linearized_centre_inside_eq10_and_close_to_eq9(centre):
    """Calibration: at the centre, the linearized trunk-set-point -> ZMP response lies inside
    G_P (1 +- |W_G|) (eq. 10) over 0.1-30 rad/s, and within 3 dB / 20 deg of eq. 9 over
    0.1-10 rad/s."""
    cal = calibration_metrics(centre.trunk_to_zmp)
    assert cal["inside_eq10_band_0p1_30"], cal
    assert cal["max_deviation_over_weight"] < 1.0
    assert cal["within_3dB_20deg_of_eq9_0p1_10"], cal
    assert abs(cal["max_gain_difference_dB_0p1_10"]) < 3.0
    assert abs(cal["max_phase_difference_deg_0p1_10"]) < 20.0
    # The numbers the report quotes (structural mode dominates near 26.6 rad/s).
    assert cal["max_gain_difference_dB_0p1_10"] == pytest.approx(1.54, abs=0.1)
    assert 0.3 < cal["max_deviation_over_weight"] < 0.6
    # DC gain and the right-half-plane zero of the minimal model match eq. 9.
    m = centre.minimal_trunk_to_zmp()
    assert float(np.real(ct.evalfr(m, 0))) == pytest.approx(-144.1 / 1.185e6, rel=0.01)
    z = m.zeros()
    rhp = sorted(x.real for x in z if x.real > 0 and abs(x.imag) < 1e-6)
    assert rhp and rhp[0] == pytest.approx(math.sqrt(144.1 / 7.1), rel=0.02)


def test_linearize_along_travel_gain_falls_off_centre():
    """Away from the SMART centre dq/dgamma (and with it |G(0)|) falls."""
    lins = linearize_along_travel((170.0, 270.0, 370.0))
    dc = [abs(float(np.real(ct.evalfr(l.minimal_trunk_to_zmp(), 0)))) for l in lins]
    assert dc[1] > dc[0] and dc[1] > dc[2]
