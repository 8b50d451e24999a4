"""The composable cascade: add_cascade into a caller's builder, an outer loop of one's own,
and the named signals of CascadeLog."""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.plant import PlantState
from biped_zmp.simulation.cascade import (
    SIGNAL_FIELDS,
    CascadeConfig,
    add_cascade,
    build_cascade_diagram,
    connect_outer_loop,
    outer_loop_controller,
)

CONFIG = CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 0.05)])


class HoldTrunk(LeafSystem):
    """A user's outer loop: hold the trunk where it starts (the ports connect_outer_loop
    needs)."""

    def __init__(self, trunk_motor_rad):
        super().__init__()
        self._hold = float(trunk_motor_rad)
        for name in ("zmp", "zmp_reference", "ankle_reference_speed"):
            self.DeclareVectorInputPort(name, 1)
        self.DeclareVectorOutputPort("trunk_motor_reference", 3, self._calc_reference)

    def _calc_reference(self, context, output: BasicVector):
        """trunk_motor_reference: the held position, zero speed and acceleration."""
        output.SetFromVector([self._hold, 0.0, 0.0])


def _run(builder, systems, zmp_port, duration_s=0.2):
    logger = LogVectorOutput(zmp_port, builder, 0.005)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    systems.set_rest_state(simulator.get_mutable_context())
    simulator.AdvanceTo(duration_s)
    return logger.FindLog(simulator.get_context()).data()[0]


def test_add_cascade_gives_the_systems_and_matches_build_cascade_diagram():
    builder = DiagramBuilder()
    systems = add_cascade(builder, CONFIG)
    assert {"platform_motion", "foot_loads", "ankle_reference", "zmp_reference"} <= set(
        systems.sources
    )
    assert systems.outer_loop is not None and systems.sensor_chain is not None
    mine = _run(builder, systems, systems.estimator.GetOutputPort("zmp"))
    cascade = build_cascade_diagram(CONFIG)
    assert cascade.systems.plant is cascade.plant
    simulator = Simulator(cascade.diagram)
    cascade.systems.set_rest_state(simulator.get_mutable_context())
    simulator.AdvanceTo(0.2)
    ref = cascade.loggers["zmp"].FindLog(simulator.get_context()).data()[0]
    np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-12)


def test_an_outer_loop_of_ones_own_plugs_in():
    builder = DiagramBuilder()
    systems = add_cascade(builder, CONFIG, outer_loop=False)
    assert systems.outer_loop is None
    hold = builder.AddSystem(HoldTrunk(systems.rest.trunk_motor_rad))
    connect_outer_loop(builder, systems, hold)
    held = _run(builder, systems, systems.zmp_output_port, 0.6)
    # The same wiring with the package's own outer loop, open loop: the trunk is held too.
    builder = DiagramBuilder()
    systems = add_cascade(builder, CONFIG, outer_loop=False)
    outer = builder.AddSystem(
        outer_loop_controller(
            CascadeConfig(foot_loads=CONFIG.foot_loads, closed_loop=False),
            systems.rest.trunk_motor_rad,
        )
    )
    connect_outer_loop(builder, systems, outer)
    open_loop = _run(builder, systems, systems.zmp_output_port, 0.6)
    assert np.all(np.isfinite(held)) and held[-1] > held[0] + 0.005  # the 1 kg at the front
    np.testing.assert_allclose(held, open_loop, atol=1e-6)


def test_the_log_gives_named_signals():
    log = build_cascade_diagram(CONFIG).simulate(0.05)
    state = log.signal("state")
    assert list(state) == list(PlantState.get_fields())
    np.testing.assert_array_equal(state["q2"], log["state"][3])
    assert set(SIGNAL_FIELDS) <= set(log.names())
    for name in log.names():
        rows = log.signal(name)
        assert len(rows) == np.asarray(log[name]).shape[0]
        assert all(v.shape == log.t.shape for v in rows.values())
    assert list(log.signal("trunk_motor_reference"))[0] == "gamma_t_rad"
