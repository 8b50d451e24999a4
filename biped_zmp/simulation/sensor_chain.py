"""The cascade's sensor chain: plant -> [load-cell fault injector] -> force-sensor estimator,
the plausibility monitor on the readings, and [the ZMP fallback gate] before the outer loop.

The systems are in :mod:`biped_zmp.model.sensor_faults`; what they do is described in
``docs/faults_and_campaigns.md``.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import MatrixGain

from biped_zmp.model.sensor_faults import (
    FAULT_RESPONSES,
    LoadCellFaultInjector,
    PlausibilityParams,
    SensorPlausibilityMonitor,
    ZmpFallbackGate,
)
from biped_zmp.util.validation import check_choice

__all__ = ["SensorChain", "wire_sensor_chain"]


@dataclass
class SensorChain:
    """What :func:`wire_sensor_chain` added, and the ports to use downstream."""

    readings_port: object  # the cell readings the estimator receives (faults applied)
    zmp_port: object  # the ZMP the outer loop should read
    injector: LoadCellFaultInjector | None = None
    plausibility: SensorPlausibilityMonitor | None = None
    gate: ZmpFallbackGate | None = None

    def logged(self) -> list:
        """``(log name, port)`` pairs worth logging: ``sensor_flags`` and, with faults,
        ``faulty_load_cell_forces`` and ``fault_active``."""
        out = []
        if self.plausibility is not None:
            out.append(("sensor_flags", self.plausibility.GetOutputPort("flags")))
        if self.injector is not None:
            out.append(
                ("faulty_load_cell_forces", self.injector.GetOutputPort("faulty_load_cell_forces"))
            )
            out.append(("fault_active", self.injector.GetOutputPort("fault_active")))
        return out

    def guarded(self) -> list:
        """``(label, port, depends_on)`` for :func:`biped_zmp.simulation.monitors.add_monitors`."""
        out = []
        if self.injector is not None:
            out.append(
                (
                    f"{self.injector.get_name()}.faulty_load_cell_forces",
                    self.injector.GetOutputPort("faulty_load_cell_forces"),
                    ("biped_plant.load_cell_forces",),
                )
            )
        return out


def wire_sensor_chain(
    builder,
    plant,
    estimator,
    zmp_reference_port,
    *,
    faults=(),
    fault_response: str = "none",
    plausibility: bool | PlausibilityParams = True,
    sample_period_s: float = 0.9e-3,
) -> SensorChain:
    """Connect plant -> [fault injector] -> estimator, the plausibility monitor, and
    [the fallback gate]; return the ZMP port the outer loop should read.

    Connects ``estimator``'s ``load_cell_forces`` input (do not connect it elsewhere).  The
    caller connects ``chain.zmp_port`` to the outer loop's ``zmp`` input.
    """
    check_choice("fault_response", fault_response, FAULT_RESPONSES)
    faults = list(faults)
    readings = plant.GetOutputPort("load_cell_forces")
    chain = SensorChain(readings_port=readings, zmp_port=estimator.GetOutputPort("zmp"))
    if faults:
        inj = builder.AddNamedSystem(
            "load_cell_fault_injector", LoadCellFaultInjector(faults, sample_period_s)
        )
        builder.Connect(readings, inj.get_input_port(0))
        readings = inj.GetOutputPort("faulty_load_cell_forces")
        chain.injector = inj
        chain.readings_port = readings
    builder.Connect(readings, estimator.get_load_cell_forces_input_port())
    if plausibility or fault_response != "none":
        params = (
            plausibility
            if isinstance(plausibility, PlausibilityParams)
            else PlausibilityParams(sample_period_s=sample_period_s)
        )
        mon = builder.AddNamedSystem(
            "sensor_plausibility_monitor", SensorPlausibilityMonitor(params)
        )
        builder.Connect(readings, mon.get_cell_readings_input_port())
        chain.plausibility = mon
    if fault_response == "hold":
        gate = builder.AddNamedSystem("zmp_fallback_gate", ZmpFallbackGate())
        builder.Connect(estimator.GetOutputPort("zmp"), gate.GetInputPort("zmp"))
        builder.Connect(zmp_reference_port, gate.GetInputPort("zmp_fallback"))
        # sensor_fault = flags[3], in a C++ MatrixGain (no Python per step).
        flag = builder.AddSystem(MatrixGain(np.array([[0.0, 0.0, 0.0, 1.0]])))
        builder.Connect(chain.plausibility.GetOutputPort("flags"), flag.get_input_port(0))
        builder.Connect(flag.get_output_port(0), gate.GetInputPort("sensor_fault"))
        chain.gate = gate
        chain.zmp_port = gate.GetOutputPort("zmp")
    return chain
