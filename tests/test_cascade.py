"""Closed-loop metrics of the cascade on the true prototype (Caballero et al. 2004, sec. 8)."""

import control as ct
import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from biped_zmp.controllers.inner_loop import SlidingModeController, add_sinusoidal_motor_reference
from biped_zmp.controllers.zmp_controller import paper_eq16_regulator
from biped_zmp.design import hinf
from biped_zmp.design.chain import design_reduced_regulator
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import BipedPlant
from biped_zmp.paper.equations import DU_OVER_DE, ERROR_SIGN, G_P_DEN, G_P_NUM
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram

# Eq. 9 of the paper: trunk motor angle [motor rad] -> normalised ZMP.
EQ9 = ct.tf(G_P_NUM, G_P_DEN)


def test_inner_loop_tracks_trunk_sinusoid_on_true_prototype():
    """1 rad/s, 50 motor-rad sinusoid on the trunk, ankle held: RMS error < 2 % of the
    amplitude after the first second; sliding variables inside the boundary layer (20)."""
    params = PrototypeParams()
    builder = DiagramBuilder()
    plant = builder.AddSystem(BipedPlant(params))
    smc = builder.AddSystem(SlidingModeController())
    ref = add_sinusoidal_motor_reference(
        builder, centre_rad=(50.0, 270.0), amplitude_rad=(0.0, 50.0), frequency_rad_per_s=(1.0, 1.0)
    )
    builder.Connect(ref, smc.GetInputPort("motor_reference"))
    builder.Connect(plant.GetOutputPort("motor_state"), smc.GetInputPort("motor_state"))
    builder.Connect(smc.GetOutputPort("motor_voltage_V"), plant.get_motor_voltage_input_port())
    for port, n in (
        (plant.get_platform_motion_input_port(), 3),
        (plant.get_foot_loads_input_port(), 4),
    ):
        src = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
        builder.Connect(src.get_output_port(), port)
    state_log = LogVectorOutput(plant.GetOutputPort("motor_state"), builder, 0.9e-3)
    phi_log = LogVectorOutput(smc.GetOutputPort("sliding_variables"), builder, 0.9e-3)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(1e-4)
    simulator.AdvanceTo(4.0)
    ctx = simulator.get_context()
    t = state_log.FindLog(ctx).sample_times()
    gamma2 = state_log.FindLog(ctx).data()[1]
    error = gamma2 - (270.0 + 50.0 * np.sin(t))
    late = t > 1.0
    rms = np.sqrt(np.mean(error[late] ** 2))
    assert rms < 0.02 * 50.0
    phi = phi_log.FindLog(ctx).data()
    assert np.abs(phi[:, late]).max() < 20.0 * 1.15, np.abs(phi[:, late]).max(axis=1)
    # Fraction of samples inside the boundary layer after the transient.
    inside = np.mean(np.abs(phi[:, late]) <= 20.0, axis=1)
    assert np.all(inside > 0.9), inside


def _zmp_after(config, duration_s):
    log = build_cascade_diagram(config).simulate(duration_s)
    return log.t, log["zmp"][0], log


def test_one_kg_at_foot_front_closed_loop_recovers_open_loop_does_not():
    load = [FootLoad(mass_kg=1.0, position_m=0.09, place_time_s=0.5)]
    t, z_closed, _ = _zmp_after(CascadeConfig(foot_loads=load), 3.5)
    _, z_open, _ = _zmp_after(CascadeConfig(foot_loads=load, closed_loop=False), 3.5)
    by_3s = t >= 0.5 + 3.0 - 1e-9
    assert np.abs(z_closed[by_3s]).max() < 0.02
    assert np.abs(z_open[by_3s]).min() > 0.02  # the open loop keeps the full shift
    # The disturbance is real: the open-loop shift is the static CoP of robot + mass.
    params = PrototypeParams()
    expected = 1.0 * 0.09 / (params.total_mass_kg + 1.0) / 0.1
    np.testing.assert_allclose(z_open[-1], expected, rtol=0.02)


def _closed_loop_poles(regulator, sign):
    # e = sign * (ref - y); u = C e; y = G u  => loop L = sign * G C with negative feedback
    loop = sign * EQ9 * regulator
    return ct.feedback(loop, 1).poles()


def test_printed_eq16_is_for_scaled_plant_and_measured_minus_reference_error():
    """The reading of the printed controller: only the scaled regulator with e = y - r gives
    a loop with a bandwidth near the paper's (settling in about 2 s)."""
    eq16 = paper_eq16_regulator()
    scaled = _closed_loop_poles(DU_OVER_DE * eq16, ERROR_SIGN)
    assert np.all(scaled.real < 0)
    assert -np.max(scaled.real) > 0.5  # slowest pole at -1.16 rad/s
    unscaled = _closed_loop_poles(eq16, ERROR_SIGN)
    assert -np.max(unscaled.real) < 1e-3  # stable but with no regulation to speak of
    wrong_sign = _closed_loop_poles(DU_OVER_DE * eq16, -ERROR_SIGN)
    assert np.any(wrong_sign.real > 0)


def test_error_sign_agrees_with_hinf_reading():
    # hinf documents the printed controllers' convention as e = zmp - zmp_ref.
    assert hinf.ZMP_MINUS_REF == "zmp - zmp_ref" and ERROR_SIGN == -1


def test_our_reduced_regulator_stabilises_eq9_and_the_prototype():
    """Our synthesized (eq. 14), BST-reduced (6th order) regulator: stable on eq. 9 and it
    brings the simulated prototype back after a 1 kg load at the foot front."""
    design = design_reduced_regulator(6)
    assert ct.poles(design.reduced_unscaled).size == 6
    assert design.cost.stable
    poles = _closed_loop_poles(design.reduced_unscaled, ERROR_SIGN)
    assert np.all(poles.real < 0)
    load = [FootLoad(mass_kg=1.0, position_m=0.09, place_time_s=0.5)]
    t, z, _ = _zmp_after(
        CascadeConfig(foot_loads=load, regulator_centre=design.reduced_unscaled), 3.5
    )
    assert np.abs(z[t >= 3.5 - 1e-9]).max() < 0.02
    assert np.all(np.isfinite(z))


def test_fixed_step_path_matches_error_controlled_reference():
    """The default fixed-step RK3 (one step per 0.9 ms sample) against Drake's error-controlled
    RK3 at 1e-7: the measured ZMP agrees to 5 % of the disturbance over a load step.  The
    saturated inner loop chatters at 556 Hz, so the two paths' chatter sequences differ
    sample by sample; the filtered ZMP is what must agree."""
    config = CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 0.2)])
    fast = build_cascade_diagram(config).simulate(1.5)
    ref = build_cascade_diagram(config).simulate(1.5, integrator="error_controlled", accuracy=1e-7)
    z_fast = np.interp(ref.t, fast.t, fast["zmp"][0])
    shift = np.abs(ref["zmp"][0]).max()
    assert shift > 0.02
    assert np.abs(z_fast - ref["zmp"][0]).max() < 0.05 * shift
