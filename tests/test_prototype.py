"""add_prototype: the plant and estimator start at a true rest."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.prototype import add_prototype, fix_unused_inputs_to_zero


@pytest.mark.parametrize("trunk_offset_motor_rad", [0.0, 200.0])
def test_the_resting_point_is_an_equilibrium_and_the_filter_has_settled(trunk_offset_motor_rad):
    params = PrototypeParams()
    trunk = params.trunk_smart.motor_angle_centre_rad + trunk_offset_motor_rad
    builder = DiagramBuilder()
    systems = add_prototype(builder, params, trunk_motor_rad=trunk)
    fix_unused_inputs_to_zero(builder, systems)
    builder.ExportInput(systems.plant.get_motor_voltage_input_port(), "motor_voltage_V")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    systems.set_rest_state(context)
    diagram.GetInputPort("motor_voltage_V").FixValue(context, systems.rest.holding_voltage_V)

    derivatives = diagram.EvalTimeDerivatives(context).CopyToVector()
    assert np.max(np.abs(derivatives)) < 1e-9
    plant_context = systems.plant.GetMyContextFromRoot(context)
    estimator_context = systems.estimator.GetMyContextFromRoot(context)
    cells = systems.plant.GetOutputPort("load_cell_forces").Eval(plant_context)
    np.testing.assert_allclose(cells, systems.rest.cell_forces_N, rtol=1e-12)
    # At rest the measured ZMP is the true one (Caballero et al. 2004, sec. 3: the ZMP from
    # the two force sensors); a filter that had not settled would show a start-up offset.
    zmp = systems.estimator.GetOutputPort("zmp").Eval(estimator_context)[0]
    true_zmp = systems.plant.GetOutputPort("true_zmp").Eval(plant_context)[0]
    assert zmp == pytest.approx(true_zmp, abs=1e-9)
    assert systems.rest.trunk_motor_rad == trunk
    assert {systems.plant.get_name(), systems.estimator.get_name()} == {
        "biped_plant",
        "force_sensor_zmp_estimator",
    }


def test_without_load_cell_connection_the_estimator_input_is_left_open():
    builder = DiagramBuilder()
    systems = add_prototype(builder, connect_load_cells=False)
    assert not builder.IsConnectedOrExported(systems.estimator.get_load_cell_forces_input_port())
