"""The simulated prototype at rest: the plant and its force-sensor ZMP estimator, added to a
``DiagramBuilder`` in one call, with the static equilibrium they start from.

Every diagram of the package (the cascade, its C++ variant, linearization, identification)
starts the same way; :func:`add_prototype` is that one place, shaped like pydrake's
``AddMultibodyPlant``: it adds the systems to the caller's builder and returns them.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import (
    BipedPlant,
    evaluate_prototype,
    holding_voltage,
    prototype_scalars,
    static_equilibrium_state,
)
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator

__all__ = [
    "RestingPoint",
    "PrototypeSystems",
    "resting_point",
    "add_prototype",
    "fix_unused_inputs_to_zero",
]


@dataclass(frozen=True)
class RestingPoint:
    """The prototype at rest with its motors at given angles (level platform, no loads)."""

    ankle_motor_rad: float
    trunk_motor_rad: float
    plant_state: np.ndarray  # BipedPlant continuous state at the static equilibrium
    holding_voltage_V: np.ndarray  # (2,) motor voltages that keep it there
    cell_forces_N: np.ndarray  # (2,) rear, front load-cell forces at rest


@dataclass(frozen=True)
class PrototypeSystems:
    """What :func:`add_prototype` added to the builder."""

    plant: BipedPlant
    estimator: ForceSensorZmpEstimator
    rest: RestingPoint

    def set_rest_state(self, root_context: Context) -> None:
        """Put the plant at its resting state in a context of the built diagram."""
        self.plant.GetMyMutableContextFromRoot(root_context).SetContinuousState(
            self.rest.plant_state
        )


def resting_point(
    params: PrototypeParams,
    ankle_motor_rad: float | None = None,
    trunk_motor_rad: float | None = None,
) -> RestingPoint:
    """Static equilibrium, holding voltage and load-cell forces at the given motor angles
    (default: the centre of each SMART)."""
    gamma1 = (
        params.ankle_smart.motor_angle_centre_rad
        if ankle_motor_rad is None
        else float(ankle_motor_rad)
    )
    gamma2 = (
        params.trunk_smart.motor_angle_centre_rad
        if trunk_motor_rad is None
        else float(trunk_motor_rad)
    )
    x0 = static_equilibrium_state(params, gamma1, gamma2)
    u0 = holding_voltage(params, x0)
    static = evaluate_prototype(prototype_scalars(params), x0, u0, (0.0, 0.0, 0.0), (0.0,) * 4)
    cells = np.array([float(v) for v in static["cells"]])
    return RestingPoint(gamma1, gamma2, x0, np.asarray(u0, float), cells)


def add_prototype(
    builder: DiagramBuilder,
    params: PrototypeParams | None = None,
    sensor_params: ForceSensorParams | None = None,
    *,
    ankle_motor_rad: float | None = None,
    trunk_motor_rad: float | None = None,
    connect_load_cells: bool = True,
) -> PrototypeSystems:
    """Add ``biped_plant`` and ``force_sensor_zmp_estimator`` to ``builder``.

    The estimator's filter starts at the load-cell forces of the resting point, so a run
    from rest shows no start-up transient. With ``connect_load_cells`` the plant's
    ``load_cell_forces`` output drives the estimator directly; pass ``False`` to put
    something (a fault injector, a sensor model of your own) in between. No other port is
    connected.
    """
    params = PrototypeParams() if params is None else params
    sensor_params = ForceSensorParams(foot=params.foot) if sensor_params is None else sensor_params
    rest = resting_point(params, ankle_motor_rad, trunk_motor_rad)
    plant = builder.AddNamedSystem("biped_plant", BipedPlant(params))
    estimator = builder.AddNamedSystem(
        "force_sensor_zmp_estimator",
        ForceSensorZmpEstimator(sensor_params, initial_cell_forces_N=tuple(rest.cell_forces_N)),
    )
    if connect_load_cells:
        builder.Connect(
            plant.GetOutputPort("load_cell_forces"), estimator.get_load_cell_forces_input_port()
        )
    return PrototypeSystems(plant=plant, estimator=estimator, rest=rest)


def fix_unused_inputs_to_zero(
    builder: DiagramBuilder,
    systems: PrototypeSystems,
    *,
    platform_motion: bool = True,
    foot_loads: bool = True,
    force_noise: bool = True,
) -> None:
    """Drive the chosen disturbance inputs with zero sources (a level, unloaded, noiseless
    rig), each a named ``zero_<port>`` system."""
    chosen = (
        ("platform_motion", platform_motion, systems.plant.get_platform_motion_input_port()),
        ("foot_loads", foot_loads, systems.plant.get_foot_loads_input_port()),
        ("force_noise", force_noise, systems.estimator.get_force_noise_input_port()),
    )
    for label, wanted, port in chosen:
        if wanted:
            source = builder.AddNamedSystem(
                f"zero_{label}", ConstantVectorSource(np.zeros(port.size()))
            )
            builder.Connect(source.get_output_port(), port)
