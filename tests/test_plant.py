"""Physics checks of the true prototype: energy, statics, dynamic reaction, linearization
against finite differences, the calibration to eq. 9, and bad input."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    FirstOrderTaylorApproximation,
    Linearize,
    LogVectorOutput,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from biped_zmp.model import core
from biped_zmp.model.params import (
    EndStopParams,
    FootParams,
    JointComplianceParams,
    LinkParams,
    MotorParams,
    PrototypeParams,
    ankle_coefficient_leg,
)
from biped_zmp.model.plant import (
    BipedPlant,
    BipedPlant_,
    PrototypeScalars,
    centre_of_mass_forward_m,
    holding_voltage,
    mechanical_energy,
    prototype_scalars,
    reflected_rigid_dynamics,
    static_equilibrium_state,
)
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator
from biped_zmp.paper.equations import G_P_DEN, G_P_NUM
from biped_zmp.paper.estimated_model import EstimatedMotorModel


def _fix_inputs(plant, context, u=(0.0, 0.0), platform=(0.0, 0.0, 0.0), loads=(0.0,) * 4):
    plant.get_motor_voltage_input_port().FixValue(context, list(u))
    plant.get_platform_motion_input_port().FixValue(context, list(platform))
    plant.get_foot_loads_input_port().FixValue(context, list(loads))


def _frictionless():
    motor = MotorParams(back_emf_V_s_per_rad=0.0, viscous_friction_N_m_s_per_rad=0.0)
    return PrototypeParams(
        ankle_motor=motor,
        trunk_motor=motor,
        ankle_compliance=JointComplianceParams(3900.0, 0.0),
        trunk_compliance=JointComplianceParams(12.4, 0.0),
        end_stops=EndStopParams(damping_N_m_s_per_rad=0.0),
    )


def test_energy_is_conserved_without_friction_and_input():
    params = _frictionless()
    plant = BipedPlant(params)
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    _fix_inputs(plant, context)
    x0 = plant.default_state()
    x0[0] += 20.0  # ankle motor off centre
    x0[1] -= 30.0  # trunk motor off centre
    x0[3] += 0.01  # trunk compliance deflected
    x0[6] = 0.05  # leg swinging
    context.SetContinuousState(x0)
    ResetIntegratorFromFlags(simulator, "runge_kutta5", 0.01)
    simulator.get_mutable_integrator().set_target_accuracy(1e-9)
    e0 = mechanical_energy(params, x0)
    simulator.AdvanceTo(5.0)
    x = context.get_continuous_state_vector().CopyToVector()
    assert abs(x[3] - x0[3]) > 0.1, "the robot must actually move for the check to mean something"
    drift = abs(mechanical_energy(params, x) - e0) / abs(e0)
    assert drift < 1e-6


@pytest.mark.parametrize("gammas", [(50.0, 270.0), (120.0, 200.0), (-60.0, 400.0)])
def test_standing_still_zmp_is_normalised_com_projection(gammas):
    params = PrototypeParams()
    plant = BipedPlant(params)
    x = static_equilibrium_state(params, *gammas)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(x)
    _fix_inputs(plant, context, u=holding_voltage(params, x))
    xdot = plant.EvalTimeDerivatives(context).CopyToVector()
    assert_allclose(xdot, 0.0, atol=1e-9)  # really standing still
    foot = params.foot
    expected = (centre_of_mass_forward_m(params, x) - foot.centre_position_m) / (
        0.5 * foot.length_m
    )
    zmp = plant.GetOutputPort("true_zmp").Eval(context)[0]
    assert_allclose(zmp, expected, rtol=1e-10, atol=1e-12)
    cells = plant.GetOutputPort("load_cell_forces").Eval(context)
    assert_allclose(cells.sum(), params.total_mass_kg * params.gravity_m_per_s2, rtol=1e-12)


@pytest.mark.parametrize("mass_kg, position_m", [(1.0, 0.09), (2.0, -0.08), (0.5, 0.0)])
def test_mass_on_foot_gives_combined_centre_of_pressure(mass_kg, position_m):
    params = PrototypeParams()
    plant = BipedPlant(params)
    x = static_equilibrium_state(params, 80.0, 250.0)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(x)
    loads = (mass_kg, position_m, 0.0, 0.0)
    _fix_inputs(plant, context, u=holding_voltage(params, x), loads=loads)
    g = params.gravity_m_per_s2
    robot_mass = params.total_mass_kg
    s_robot = centre_of_mass_forward_m(params, x)
    # Combined centre of pressure of robot and added mass (closed form, statics).
    s_cop = (robot_mass * s_robot + mass_kg * position_m) / (robot_mass + mass_kg)
    cells = plant.GetOutputPort("load_cell_forces").Eval(context)
    foot = params.foot
    measured = (
        cells[0] * foot.rear_cell_position_m + cells[1] * foot.front_cell_position_m
    ) / cells.sum()
    assert_allclose(measured, s_cop, rtol=1e-10, atol=1e-12)
    assert_allclose(cells.sum(), (robot_mass + mass_kg) * g, rtol=1e-12)


def test_dynamic_reaction_equals_momentum_rate_under_platform_motion():
    """Cell loads (normal) and their moment equal d/dt of the system's momentum, platform
    motion included: checked against a second difference of the simulated centre of mass."""
    params = PrototypeParams()
    plant_params = params
    builder = DiagramBuilder()
    plant = builder.AddSystem(BipedPlant(plant_params))
    times = np.linspace(0.0, 2.0, 401)
    tilt = 0.05 * np.sin(2 * np.pi * 1.5 * times)
    traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        times, tilt.reshape(1, -1), np.zeros((1, 1)), np.zeros((1, 1))
    )
    source = builder.AddSystem(TrajectorySource(traj, output_derivative_order=2))
    builder.Connect(source.get_output_port(), plant.get_platform_motion_input_port())
    u = builder.AddSystem(ConstantVectorSource(holding_voltage(params, plant.default_state())))
    builder.Connect(u.get_output_port(), plant.get_motor_voltage_input_port())
    loads = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    builder.Connect(loads.get_output_port(), plant.get_foot_loads_input_port())
    state_log = LogVectorOutput(plant.GetOutputPort("state"), builder, 2e-4)
    cell_log = LogVectorOutput(plant.GetOutputPort("load_cell_forces"), builder, 2e-4)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ResetIntegratorFromFlags(simulator, "runge_kutta5", 1e-3)
    simulator.get_mutable_integrator().set_target_accuracy(1e-11)
    simulator.AdvanceTo(1.0)
    context = simulator.get_context()
    t = state_log.FindLog(context).sample_times()
    X = state_log.FindLog(context).data()
    cells = cell_log.FindLog(context).data()
    alpha = np.array([traj.value(ti)[0, 0] for ti in t])
    # World centre of mass (backward x, z) of foot + leg + trunk, from the state alone.
    K = PrototypeScalars(params)
    masses = np.array([K.mf, K.m1, K.m2])
    com = []
    for a, x in zip(alpha, X.T):
        ca, sa = math.cos(a), math.sin(a)
        th1, th2 = a + x[2], a + x[2] + x[3]
        fx, fz = K.foot_com
        pts = [(ca * fx + sa * fz, -sa * fx + ca * fz)]
        ax_, az_ = sa * K.ankle_z, ca * K.ankle_z
        pts.append((ax_ + K.lc1 * math.sin(th1), az_ + K.lc1 * math.cos(th1)))
        pts.append(
            (
                ax_ + K.l1 * math.sin(th1) + K.lc2 * math.sin(th2),
                az_ + K.l1 * math.cos(th1) + K.lc2 * math.cos(th2),
            )
        )
        pts = np.array(pts)
        com.append(masses @ pts / masses.sum())
    com = np.array(com)
    dt = t[1] - t[0]
    acc = (com[2:] - 2 * com[1:-1] + com[:-2]) / dt**2
    total = masses.sum()
    force = total * (acc + np.array([0.0, params.gravity_m_per_s2]))  # F = m (a - g_vec)
    a_mid = alpha[1:-1]
    normal = force[:, 0] * np.sin(a_mid) + force[:, 1] * np.cos(a_mid)
    measured = cells[:, 1:-1].sum(axis=0)
    # The dynamic part is several newtons; the second difference is accurate to ~1e-3 N.
    assert np.ptp(measured) > 1.0
    # Skip the first 50 ms: the clamped spline's jerk jumps at its first knots and the second
    # difference smears them.  Elsewhere the second difference is accurate to ~1e-4 N.
    keep = t[1:-1] > 0.05
    assert_allclose(measured[keep], normal[keep], atol=2e-4 * np.ptp(measured))


def _linearization_check(system, context, rel_tol):
    lin = FirstOrderTaylorApproximation(
        system,
        context,
        input_port_index=system.get_input_port(0).get_index(),
        output_port_index=system.GetOutputPort(OUTPUT).get_index(),
    )
    return lin


OUTPUT = "load_cell_forces"


def _finite_difference_jacobians(system, context, output_port, input_port, h=1e-6):
    x0 = context.get_continuous_state_vector().CopyToVector()
    u0 = input_port.Eval(context).copy()

    def f(x, u):
        c = context.Clone()
        c.SetContinuousState(x)
        input_port.FixValue(c, u)
        return (system.EvalTimeDerivatives(c).CopyToVector(), output_port.Eval(c).copy())

    n, m = len(x0), len(u0)
    fx0, y0 = f(x0, u0)
    A = np.zeros((n, n))
    C = np.zeros((len(y0), n))
    B = np.zeros((n, m))
    D = np.zeros((len(y0), m))
    for k in range(n):
        step = h * max(1.0, abs(x0[k]))
        dx = np.zeros(n)
        dx[k] = step
        (fp, yp), (fm, ym) = f(x0 + dx, u0), f(x0 - dx, u0)
        A[:, k] = (fp - fm) / (2 * step)
        C[:, k] = (yp - ym) / (2 * step)
    for k in range(m):
        step = h * max(1.0, abs(u0[k]))
        du = np.zeros(m)
        du[k] = step
        (fp, yp), (fm, ym) = f(x0, u0 + du), f(x0, u0 - du)
        B[:, k] = (fp - fm) / (2 * step)
        D[:, k] = (yp - ym) / (2 * step)
    return A, B, C, D


def _assert_relative(a, b, rtol):
    scale = max(np.abs(b).max(), 1e-300)
    assert np.abs(a - b).max() <= rtol * scale, (np.abs(a - b).max(), scale)


def test_linearize_plant_matches_central_differences():
    params = PrototypeParams()
    plant = BipedPlant(params)
    context = plant.CreateDefaultContext()
    x = static_equilibrium_state(params, 50.0, 270.0)
    context.SetContinuousState(x)
    _fix_inputs(plant, context, u=holding_voltage(params, x))
    lin = Linearize(
        plant,
        context,
        input_port_index=plant.get_motor_voltage_input_port().get_index(),
        output_port_index=plant.GetOutputPort("load_cell_forces").get_index(),
    )
    A, B, C, D = _finite_difference_jacobians(
        plant,
        context,
        plant.GetOutputPort("load_cell_forces"),
        plant.get_motor_voltage_input_port(),
    )
    for exact, numeric in ((lin.A(), A), (lin.B(), B), (lin.C(), C), (lin.D(), D)):
        _assert_relative(exact, numeric, 1e-6)


def test_linearize_plant_plus_estimator_matches_central_differences():
    params = PrototypeParams()
    builder = DiagramBuilder()
    plant = builder.AddSystem(BipedPlant(params))
    x = static_equilibrium_state(params, 50.0, 270.0)
    weight = params.total_mass_kg * params.gravity_m_per_s2
    estimator = builder.AddSystem(
        ForceSensorZmpEstimator(
            ForceSensorParams(foot=params.foot), initial_cell_forces_N=(weight / 2, weight / 2)
        )
    )
    builder.Connect(
        plant.GetOutputPort("load_cell_forces"), estimator.get_load_cell_forces_input_port()
    )
    builder.ExportInput(plant.get_motor_voltage_input_port(), "motor_voltage_V")
    for port, value in (
        (plant.get_platform_motion_input_port(), np.zeros(3)),
        (plant.get_foot_loads_input_port(), np.zeros(4)),
        (estimator.get_force_noise_input_port(), np.zeros(2)),
    ):
        src = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(src.get_output_port(), port)
    builder.ExportOutput(estimator.GetOutputPort("zmp"), "zmp")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.GetMyContextFromRoot(context).SetContinuousState(x)
    diagram.get_input_port(0).FixValue(context, holding_voltage(params, x))
    lin = Linearize(
        diagram,
        context,
        input_port_index=diagram.get_input_port(0).get_index(),
        output_port_index=diagram.get_output_port(0).get_index(),
    )
    A, B, C, D = _finite_difference_jacobians(
        diagram, context, diagram.get_output_port(0), diagram.get_input_port(0)
    )
    for exact, numeric in ((lin.A(), A), (lin.B(), B), (lin.C(), C), (lin.D(), D)):
        _assert_relative(exact, numeric, 1e-6)


def test_system_outputs_are_the_one_call_float_core():
    """The system's derivatives and force outputs are the one-call ``core.prototype`` bit
    for bit (its cache and ports pass the numbers on; the compiled kernel is checked against
    this system), across the end stops, the amplifier limit, a tilting platform and loads."""
    params = PrototypeParams()
    plant = BipedPlant(params)
    K = prototype_scalars(params)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(7)
    x0 = plant.default_state()
    for _ in range(40):
        x = x0 + rng.normal(0.0, [60.0, 60.0, 0.02, 0.02, 40.0, 40.0, 0.5, 0.5])
        # Half the samples past an end stop (the crank's limits are motor angles).
        if rng.random() < 0.5:
            x[0] = K.stop_hi[0] + rng.uniform(0.0, 5.0)
            x[1] = K.stop_lo[1] - rng.uniform(0.0, 5.0)
        u = rng.uniform(-20.0, 20.0, 2)  # beyond the 12 V limit too
        platform = rng.normal(0.0, [0.05, 0.3, 2.0])
        loads = [rng.uniform(0.0, 2.0), rng.uniform(-0.05, 0.1), 0.0, 0.0]
        context.SetContinuousState(x)
        _fix_inputs(plant, context, u, platform, loads)
        y = core.prototype(
            K.core, x.tolist(), u.tolist(), platform.tolist(), [float(v) for v in loads], True
        )
        xdot = plant.EvalTimeDerivatives(context).CopyToVector()
        assert np.array_equal(xdot, y[:8])
        assert np.array_equal(plant.GetOutputPort("load_cell_forces").Eval(context), y[10:12])
        assert np.array_equal(plant.GetOutputPort("true_zmp").Eval(context), y[14:15])


def test_scalar_conversion_keeps_parameters():
    params = dataclasses.replace(PrototypeParams(), trunk=LinkParams(1.2, 0.25, 0.05, 0.003))
    plant = BipedPlant(params)
    ad = plant.ToAutoDiffXd()
    assert ad.params == params
    assert ad.num_continuous_states() == 8
    assert isinstance(plant, BipedPlant_[float])


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: LinkParams(0.0, 0.3, 0.1, 0.01), "mass_kg"),
        (lambda: LinkParams(-1.0, 0.3, 0.1, 0.01), "mass_kg"),
        (lambda: LinkParams(1.0, 0.0, 0.1, 0.01), "length_m"),
        (lambda: LinkParams(1.0, 0.3, 0.1, -0.01), "inertia_about_com_kg_m2"),
        (lambda: MotorParams(rotor_inertia_kg_m2=0.0), "rotor_inertia_kg_m2"),
        (lambda: MotorParams(voltage_limit_V=-1.0), "voltage_limit_V"),
        (lambda: MotorParams(back_emf_V_s_per_rad=-0.1), "back_emf_V_s_per_rad"),
        (lambda: FootParams(front_edge_position_m=-0.2), "front_edge_position_m"),
        (lambda: FootParams(front_cell_position_m=0.15), "front_cell_position_m"),
        (lambda: FootParams(rear_cell_position_m=0.0, front_cell_position_m=0.02), "span the foot"),
        (lambda: FootParams(mass_kg=0.0), "mass_kg"),
        (lambda: JointComplianceParams(0.0, 0.1), "stiffness_N_m_per_rad"),
        (lambda: EndStopParams(crank_limit_fraction=1.0), "crank_limit_fraction"),
    ],
)
def test_bad_parameters_name_the_field(make, field):
    with pytest.raises(ValueError, match=field) as info:
        make()
    assert "allowed range" in str(info.value)


def test_motor_angle_outside_travel_is_rejected():
    with pytest.raises(ValueError, match="gamma"):
        static_equilibrium_state(PrototypeParams(), 5000.0, 270.0)


@pytest.mark.parametrize("gamma", [(50.0, 270.0), (150.0, 370.0), (-100.0, 100.0), (250.0, 500.0)])
def test_reflected_true_dynamics_against_the_printed_estimate(gamma):
    """How the true prototype relates to the controller's estimate (sec. 8), with the
    tolerances the README documents.  The estimate's numbers are the paper's; the true
    prototype reproduces eq. 9 instead (see biped_zmp.model.params)."""
    est = EstimatedMotorModel()
    true = reflected_rigid_dynamics(PrototypeParams(), gamma)
    # Phi: same motor constants, k_e + (R/k_t) b = 0.02 + 200 * 9.5e-5 = 0.039 V s/rad.
    assert_allclose(np.diag(true["Phi"]), np.diag(est.damping_matrix()), rtol=1e-3)
    # Psi: the rotor inertia dominates; the true reflected links are lighter than estimated:
    # ankle 0.81-0.90 of the estimate, trunk 0.48-0.74 (its link is 3 kg, not the estimate's
    # ~0.6 kg m^2 about the hip).
    ratio = np.diag(true["Psi"]) / np.diag(est.inertia_matrix(gamma))
    assert 0.8 <= ratio[0] <= 1.0 and 0.45 <= ratio[1] <= 0.8, ratio
    assert np.all(np.linalg.eigvalsh(true["Psi"]) > 0)


def test_gravity_coefficients_true_versus_estimate():
    """The ankle-coefficient calibration keeps the estimate's 20.84 N m at the ankle; in both
    calibrations the trunk's is eq. 9's (1.47 N m), 9.2 times below the estimate's 13.49 N m,
    and the default (printed-ratio) keeps 1.545 times the trunk's at the ankle, the printed
    20.84 / 13.49 (the documented tension, docs/calibration.md)."""
    printed_ankle, printed_trunk = EstimatedMotorModel().gravity_torque_N_m  # Delta_hat
    for p, expected_ankle in (
        (PrototypeParams(leg=ankle_coefficient_leg()), printed_ankle),
        (PrototypeParams(), None),
    ):
        g = p.gravity_m_per_s2
        ankle = (p.leg.mass_kg * p.leg.com_distance_m + p.trunk.mass_kg * p.leg.length_m) * g
        trunk = p.trunk.mass_kg * p.trunk.com_distance_m * g
        assert_allclose(printed_trunk / trunk, 9.17, rtol=1e-2)
        if expected_ankle is not None:
            assert_allclose(ankle, expected_ankle, rtol=2e-3)
        else:
            # The static gains see the trunk through its compliance, which lets gravity lean
            # it 1/(1 - m2 g lc2 / k2) = 1.134 times further (docs/calibration.md): with that
            # factor the coefficients stand as the printed (20.84 + 13.49) / 13.49.
            k2 = p.trunk_compliance.stiffness_N_m_per_rad
            lean = k2 / (k2 - trunk)
            assert_allclose(
                (ankle + lean * trunk) / (lean * trunk),
                (printed_ankle + printed_trunk) / printed_trunk,
                rtol=0.01,
            )


def test_eq9_dc_gain_and_zero_from_the_rigid_prototype():
    """The calibration's closed forms (docs/calibration.md): eq. 9's DC gain -144.1/1.185e6 per
    motor rad and zeros at +-sqrt(144.1/7.1) = 4.505 rad/s, from the prototype's masses (rigid
    ankle, compliant trunk at DC)."""
    p = PrototypeParams()
    g = p.gravity_m_per_s2
    m2lc2 = p.trunk.mass_kg * p.trunk.com_distance_m
    k2 = p.trunk_compliance.stiffness_N_m_per_rad
    dq_dgamma = 1.0 / 472.0  # trunk SMART at its centre: a_2 / 236 (tests/test_smart.py)
    dc = -m2lc2 * k2 / (k2 - m2lc2 * g) / (p.total_mass_kg * 0.5 * p.foot.length_m) * dq_dgamma
    assert_allclose(dc, G_P_NUM[-1] / G_P_DEN[-1], rtol=5e-3)
    h_eff = (
        p.foot.ankle_height_m
        + p.leg.length_m
        + p.trunk.com_distance_m
        + p.trunk.inertia_about_com_kg_m2 / m2lc2
    )
    assert_allclose(math.sqrt(g / h_eff), math.sqrt(-G_P_NUM[-1] / G_P_NUM[0]), rtol=5e-3)
