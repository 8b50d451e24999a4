"""Physics checks of the single-support plant (Caballero et al. 2004, sec. 4, Figs. 3-4):
energy, the tipping event against the ZMP crossing, statics, the landing impact,
linearization against finite differences, scalar conversion and bad input."""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.primitives import Linearize
from scipy.integrate import solve_ivp

from biped_zmp.model.params import EndStopParams, MotorParams
from biped_zmp.model.single_support import (
    FLAT,
    HEEL,
    TOE,
    SingleSupportModel,
    SingleSupportPlant,
    SingleSupportPlant_,
)
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.sysid.linearize import central_difference_linearization


def _frictionless():
    motor = MotorParams(back_emf_V_s_per_rad=0.0, viscous_friction_N_m_s_per_rad=0.0)
    return SingleSupportParams(
        ankle_motor=motor,
        trunk_motor=motor,
        swing_motor=motor,
        end_stops=EndStopParams(damping_N_m_s_per_rad=0.0),
    )


def _fix(plant, context, u=(0.0, 0.0, 0.0), force=(0.0, 0.0)):
    plant.get_motor_voltage_input_port().FixValue(context, list(u))
    plant.get_trunk_external_force_input_port().FixValue(context, list(force))


def _simulator(plant, accuracy=1e-9):
    simulator = Simulator(plant)
    ResetIntegratorFromFlags(simulator, "runge_kutta5", 0.01)
    simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    simulator.get_mutable_context().SetAccuracy(accuracy)
    return simulator


@pytest.mark.parametrize(
    "mode, start",
    [
        (FLAT, dict(g1d=-20.0, g2d=10.0, g3d=30.0)),
        (TOE, dict(q1=-0.14, phid=-0.2, g1d=-15.0, g2d=20.0)),
        (HEEL, dict(q1=0.14, phid=0.2, g1d=15.0, g3d=-20.0)),
    ],
)
def test_energy_is_conserved_without_friction_and_input(mode, start):
    params = _frictionless()
    plant = SingleSupportPlant(params, mode=mode)
    simulator = _simulator(plant, 1e-10)
    context = simulator.get_mutable_context()
    _fix(plant, context)
    model = plant.model
    x0 = plant.default_state()
    if "q1" in start:  # lean the stance leg over the pivot edge so that the foot keeps rotating
        x0[1] = model.linkages[0].motor_angle(start["q1"])
    for key, index in (("phid", 4), ("g1d", 5), ("g2d", 6), ("g3d", 7)):
        x0[index] = start.get(key, 0.0)
    context.SetContinuousState(x0)
    e0 = model.mechanical_energy(mode, x0)
    simulator.AdvanceTo(0.6)
    x = context.get_continuous_state_vector().CopyToVector()
    assert np.max(np.abs(x[1:4] - x0[1:4])) > 5.0, "the motors must move"
    if mode != FLAT:
        assert -mode * x[0] > 0.02, "the foot must rotate about its edge"
    drift = abs(model.mechanical_energy(mode, x) - e0)
    assert drift < 1e-7 * abs(e0), drift


def test_foot_starts_to_rotate_when_the_zmp_reaches_the_toe():
    """A steady forward push on the unpowered robot: the witness switches to the toe mode
    at the instant the flat foot's ZMP reaches +1 (found independently by solve_ivp)."""
    model = SingleSupportModel()
    u, force = (0.0, 0.0, 0.0), (40.0, 0.0)

    def flat(t, x):
        return model.evaluate(FLAT, x, u, force, want_forces=False)["xdot"]

    def reaches_toe(t, x):
        return model.zmp(model.evaluate(FLAT, x, u, force)) - 1.0

    reaches_toe.terminal = True
    ref = solve_ivp(
        flat,
        (0.0, 1.0),
        model.rest_state(),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        events=reaches_toe,
    )
    t_cross = float(ref.t_events[0][0])
    assert 0.3 < t_cross < 0.8

    plant = SingleSupportPlant()
    simulator = _simulator(plant, 1e-8)
    context = simulator.get_mutable_context()
    _fix(plant, context, u, force)
    simulator.AdvanceTo(0.5)
    assert plant.current_mode(context) == FLAT
    assert plant.GetOutputPort("true_zmp").Eval(context)[0] < 1.0
    simulator.AdvanceTo(0.6)
    mode, t_switch, count, t_first = context.get_discrete_state(
        plant.mode_state_index()
    ).get_value()
    assert (mode, count, t_first) == (TOE, 1, t_switch)
    assert abs(t_switch - t_cross) < 1e-6, t_switch - t_cross
    # The foot really rotates about the toe: heel up, all the load on the toe cell.
    assert plant.GetOutputPort("foot_angle").Eval(context)[0] < -1e-4
    assert plant.GetOutputPort("true_zmp").Eval(context)[0] == pytest.approx(1.0, abs=1e-12)
    rear, front = plant.GetOutputPort("load_cell_forces").Eval(context)
    assert rear == pytest.approx(0.0, abs=1e-9) and front > 500.0


def test_rotating_foot_lands_with_a_plastic_impact():
    """Rotating about the toe toward the ground: the landing witness fires at foot angle 0,
    the foot stops, and only the foot coordinate receives the impulse."""
    params = _frictionless()
    plant = SingleSupportPlant(params)
    simulator = _simulator(plant, 1e-9)
    context = simulator.get_mutable_context()
    _fix(plant, context)
    x0 = plant.default_state()
    x0[0], x0[4] = -0.01, 0.3  # heel up, coming down
    context.SetContinuousState(x0)
    context.get_mutable_discrete_state(plant.mode_state_index()).SetFromVector(
        [TOE, 0.0, 0.0, -1.0]
    )
    model = plant.model
    # Hand-check the impact map on the pre-impact state at the same configuration.
    before = x0.copy()
    before[0] = 0.0
    after = np.array(model.landing_impact(TOE, before))
    M = np.array(
        model.evaluate(TOE, before, (0, 0, 0), (0, 0), want_forces=False)["mass_matrix"],
        dtype=float,
    )
    jump = M @ (after[4:] - before[4:])
    assert after[4] == 0.0 and np.allclose(jump[1:], 0.0, atol=1e-12 * abs(jump[0]))
    assert model.mechanical_energy(FLAT, after) < model.mechanical_energy(TOE, before)
    simulator.AdvanceTo(0.2)
    mode, t_land, count, t_first = context.get_discrete_state(plant.mode_state_index()).get_value()
    assert count >= 1 and 0.0 < t_first < 0.1
    x = context.get_continuous_state_vector().CopyToVector()
    if mode == FLAT:
        assert x[0] == 0.0 and x[4] == 0.0


@pytest.mark.parametrize(
    "gamma", [(50.0, 270.0, 270.0), (90.0, 330.0, 200.0), (20.0, 200.0, 350.0)]
)
def test_zmp_at_rest_is_the_centre_of_mass_projection(gamma):
    plant = SingleSupportPlant()
    context = plant.CreateDefaultContext()
    model = plant.model
    x = model.rest_state(gamma)
    context.SetContinuousState(x)
    _fix(plant, context, u=model.holding_voltage(x))
    xdot = plant.EvalTimeDerivatives(context).CopyToVector()
    assert np.max(np.abs(xdot)) < 1e-9
    com = model.centre_of_mass_forward_m(FLAT, x)
    half = 0.5 * plant.params.foot.length_m
    assert plant.GetOutputPort("true_zmp").Eval(context)[0] == pytest.approx(com / half, abs=1e-12)
    cells = plant.GetOutputPort("load_cell_forces").Eval(context)
    weight = plant.params.total_mass_kg * plant.params.gravity_m_per_s2
    assert cells.sum() == pytest.approx(weight, rel=1e-12)


def test_linearize_flat_mode_matches_central_differences():
    plant = SingleSupportPlant(mode=FLAT)
    context = plant.CreateDefaultContext()
    x = plant.model.rest_state((60.0, 300.0, 250.0))
    context.SetContinuousState(x)
    _fix(plant, context, u=plant.model.holding_voltage(x))
    outputs = ["true_zmp", "load_cell_forces"]
    blocks = [
        Linearize(
            plant,
            context,
            input_port_index=plant.get_motor_voltage_input_port().get_index(),
            output_port_index=plant.GetOutputPort(o).get_index(),
        )
        for o in outputs
    ]
    A, B = blocks[0].A(), blocks[0].B()
    C = np.vstack([b.C() for b in blocks])
    D = np.vstack([b.D() for b in blocks])
    numeric = central_difference_linearization(
        plant, context, "motor_voltage_V", outputs, relative_step=1e-6
    )
    for exact, approx in zip((A, B, C, D), numeric):
        scale = max(np.abs(approx).max(), 1e-300)
        assert np.abs(exact - approx).max() <= 1e-6 * scale


def test_scalar_conversion_keeps_parameters_and_mode():
    params = SingleSupportParams(push_height_above_hip_m=0.3)
    for mode in (None, FLAT, TOE):
        plant = SingleSupportPlant(params, mode=mode)
        ad = plant.ToAutoDiffXd()
        assert isinstance(ad, SingleSupportPlant_[AutoDiffXd])
        assert ad.params == params and ad.fixed_mode == mode
        context = ad.CreateDefaultContext()
        ad.get_motor_voltage_input_port().FixValue(context, [AutoDiffXd(1.0)] * 3)
        ad.get_trunk_external_force_input_port().FixValue(context, [AutoDiffXd(0.0)] * 2)
        assert math.isfinite(ad.GetOutputPort("true_zmp").Eval(context)[0].value())


@pytest.mark.parametrize(
    "change, field",
    [
        (dict(push_height_above_hip_m=2.0), "push_height_above_hip_m"),
        (dict(fall_foot_angle_rad=0.0), "fall_foot_angle_rad"),
        (dict(min_normal_load_N=-1.0), "min_normal_load_N"),
        (dict(leg="leg"), "leg"),
    ],
)
def test_bad_parameters_name_the_field(change, field):
    with pytest.raises(
        ValueError, match=f"SingleSupportParams.{field} = .* is outside the allowed range"
    ):
        SingleSupportParams(**change)


def test_bad_mode_and_motor_angle_are_refused():
    with pytest.raises(ValueError, match="SingleSupportPlant.mode = 2"):
        SingleSupportPlant(mode=2)
    with pytest.raises(ValueError, match="gamma = "):
        SingleSupportModel().rest_state((50.0, 270.0, 5000.0))
