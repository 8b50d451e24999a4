"""Eq. 2 (Caballero et al. 2004, sec. 4): closed-form coefficients against the full plant."""

import dataclasses

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import PrototypeScalars, evaluate_prototype
from biped_zmp.model.prototype import resting_point
from biped_zmp.model.reduced_order_zmp import (
    ReducedOrderZmpModel,
    eq2_coefficients,
    eq2_zmp,
    trunk_eq2_coefficients,
)
from biped_zmp.paper import equations as paper


def _stiff(params: PrototypeParams, factor: float = 1e3) -> PrototypeParams:
    def stiffer(c):
        return dataclasses.replace(c, stiffness_N_m_per_rad=factor * c.stiffness_N_m_per_rad)

    return dataclasses.replace(
        params,
        ankle_compliance=stiffer(params.ankle_compliance),
        trunk_compliance=stiffer(params.trunk_compliance),
    )


def _full_static_zmp(params, ankle_motor_rad, trunk_motor_rad):
    """The full plant's centre of pressure at its static equilibrium, from its cell forces."""
    rest = resting_point(params, ankle_motor_rad, trunk_motor_rad)
    out = evaluate_prototype(
        PrototypeScalars(params),
        rest.plant_state,
        rest.holding_voltage_V,
        (0.0, 0.0, 0.0),
        (0.0,) * 4,
    )
    rear, front = out["cells"]
    foot = params.foot
    cop = (rear * foot.rear_cell_position_m + front * foot.front_cell_position_m) / (rear + front)
    return (cop - foot.centre_position_m) / (0.5 * foot.length_m)


@pytest.mark.parametrize("trunk_offset_motor_rad", [-300.0, -150.0, 0.0, 120.0, 250.0])
def test_static_eq2_is_the_full_plant_at_rest_with_rigid_joints(trunk_offset_motor_rad):
    params = PrototypeParams()
    trunk = params.trunk_smart.motor_angle_centre_rad + trunk_offset_motor_rad
    ankle = params.ankle_smart.motor_angle_centre_rad + 20.0
    reduced = eq2_zmp(params, (ankle, trunk), (0.0, 0.0), (0.0, 0.0))
    # Stiffer joints leave a smaller static deflection: the gap closes as 1/stiffness, so
    # eq. 2 is the rigid limit of the full plant.
    gaps = [
        abs(reduced - _full_static_zmp(_stiff(params, factor), ankle, trunk))
        for factor in (1e4, 1e5)
    ]
    assert gaps[1] <= 1e-5 * abs(reduced) + 1e-12
    assert gaps[1] == pytest.approx(gaps[0] / 10, rel=0.05, abs=1e-12)


def test_the_joint_compliance_raises_the_static_gain_by_the_gravity_stiffness_ratio():
    """With compliant joints the static gain grows by 1/(1 - m2 g lc2 / k2) (the trunk
    leans further under its own weight): the model uncertainty of Fig. 6, not eq. 2."""
    params = PrototypeParams()
    centre = params.trunk_smart.motor_angle_centre_rad
    step = 5.0
    full = (
        _full_static_zmp(params, 50.0, centre + step)
        - _full_static_zmp(params, 50.0, centre - step)
    ) / (2 * step)
    trunk = params.trunk
    ratio = (
        trunk.mass_kg
        * params.gravity_m_per_s2
        * trunk.com_distance_m
        / (params.trunk_compliance.stiffness_N_m_per_rad)
    )
    assert full / trunk_eq2_coefficients(params).alpha_1 == pytest.approx(1 / (1 - ratio), rel=0.01)


def test_the_linearised_eq2_has_eq9s_right_half_plane_zero():
    """alpha_1/alpha_3 = c0/c3 of eq. 9: the zero pair at sqrt(144.1/7.1) = 4.505 rad/s."""
    c3, _, minus_c0 = paper.G_P_NUM
    coefficients = trunk_eq2_coefficients()
    assert coefficients.alpha_3 / coefficients.alpha_1 == pytest.approx(-c3 / minus_c0, rel=2e-3)
    assert coefficients.zero_rad_s == pytest.approx(np.sqrt(-minus_c0 / c3), rel=1e-3)


def test_coefficients_are_the_derivatives_of_eq2():
    params = PrototypeParams()
    gamma = np.array([60.0, 400.0])
    c = eq2_coefficients(params, gamma)
    gradient = [
        (eq2_zmp(params, gamma + h, (0, 0), (0, 0)) - eq2_zmp(params, gamma - h, (0, 0), (0, 0)))
        / 2e-3
        for h in 1e-3 * np.eye(2)
    ]
    np.testing.assert_allclose(gradient, c.alpha_1, rtol=1e-6)
    speeds, accelerations = np.array([3.0, -20.0]), np.array([40.0, 500.0])
    expected = c.zmp_static - speeds @ c.alpha_2 @ speeds - c.alpha_3 @ accelerations
    assert eq2_zmp(params, gamma, speeds, accelerations) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(c.alpha_2, c.alpha_2.T)


def test_the_gamma_dot_squared_term_is_the_smart_curvature():
    """At the upright centre only d2q/dgamma2 makes the speed term: the centrifugal terms of
    the links vanish when the trunk's centre of mass is above the ankle."""
    params = PrototypeParams()
    c = trunk_eq2_coefficients(params)
    assert c.alpha_2 != 0.0
    from biped_zmp.model.smart import SmartLinkage

    _, dq, d2q = SmartLinkage(params.trunk_smart).joint_angle_derivatives(
        params.trunk_smart.motor_angle_centre_rad
    )
    assert c.alpha_2 / c.alpha_3 == pytest.approx(d2q / dq, rel=1e-9)


def test_the_system_outputs_eq2_and_converts_to_autodiff():
    params = PrototypeParams()
    builder = DiagramBuilder()
    model = builder.AddSystem(ReducedOrderZmpModel(params))
    values = {
        "motor_angles": [55.0, 300.0],
        "motor_speeds": [1.0, 10.0],
        "motor_accelerations": [-5.0, 80.0],
    }
    for name, value in values.items():
        source = builder.AddSystem(ConstantVectorSource(np.array(value)))
        builder.Connect(source.get_output_port(), model.GetInputPort(name))
    builder.ExportOutput(model.GetOutputPort("zmp"), "zmp")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    zmp = diagram.GetOutputPort("zmp").Eval(context)[0]
    assert zmp == pytest.approx(eq2_zmp(params, *values.values()), rel=1e-12)
    ad = model.ToAutoDiffXd()
    assert ad.HasDirectFeedthrough(0, 0)
    ad_context = ad.CreateDefaultContext()
    ad.GetInputPort("motor_angles").FixValue(
        ad_context, [AutoDiffXd(55.0, [1.0]), AutoDiffXd(300.0, [0.0])]
    )
    ad.GetInputPort("motor_speeds").FixValue(ad_context, [AutoDiffXd(0.0)] * 2)
    ad.GetInputPort("motor_accelerations").FixValue(ad_context, [AutoDiffXd(0.0)] * 2)
    derivative = ad.GetOutputPort("zmp").Eval(ad_context)[0].derivatives()[0]
    assert derivative == pytest.approx(eq2_coefficients(params, (55.0, 300.0)).alpha_1[0], rel=1e-9)


def test_an_operating_point_off_the_smart_travel_is_refused():
    with pytest.raises(ValueError, match="motor"):
        eq2_coefficients(PrototypeParams(), (50.0, 5000.0))
