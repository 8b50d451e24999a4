"""C++ fast path of the cascade diagram, built from the readable LeafSystems.

:func:`build_cascade_diagram_cxx` is the one assembly of
:func:`biped_zmp.simulation.cascade.build_cascade_diagram` (same plant, outer loop, ports, loggers and
initial state) with three parts replaced by Drake C++ systems derived from the Python ones,
so the LeafSystems stay the one source of truth:

* the force-sensor estimator becomes a ``SymbolicVectorSystem`` built from
  ``ForceSensorZmpEstimator.ToSymbolic()`` (its derivatives and outputs evaluated on
  symbolic variables; :func:`symbolic_estimator`);
* the sliding-mode law becomes a stateless ``SymbolicVectorSystem`` built from
  ``SlidingModeController.ToSymbolic().control`` followed by a C++ ``ZeroOrderHold`` at the
  inner-loop period (:func:`symbolic_sliding_mode`): the same sample-and-hold as the discrete
  LeafSystem;
* disturbance sources that are piecewise constant in time become ``ConstantVectorSource`` /
  ``TrajectorySource`` (zero-order-hold ``PiecewisePolynomial`` through the Python source's own
  values at its switching times; :func:`cxx_sources`); others stay Python.

The plant stays a Python LeafSystem: its ``ToSymbolic`` form evaluated by a
``SymbolicVectorSystem`` costs about 0.6 ms per derivative (Drake evaluates the expression
tree without common-subexpression elimination: the SMART kinematics and the accelerations
are repeated inside every force expression) against about 15 us for the float path.  The
outer loop (``ZmpHinfController``, not scalar-convertible) stays Python too.

Two Drake behaviours shape this (pydrake 1.51):

* a ``SymbolicVectorSystem`` without state aborts the process in
  ``DoCalcTimeDerivatives`` (``dynamics_.size() > 0`` fails) once the diagram has continuous
  state: the stateless law gets one dummy continuous state with zero derivative;
* a ``SymbolicVectorSystem``'s default state is zero: the estimator's state is written as the
  deviation from its initial value, so the diagram's default context starts where the Python
  estimator does.

``tests/test_bench.py`` checks this path against the reference diagram.
"""

from __future__ import annotations

import numpy as np
from pydrake.symbolic import Expression, MakeVectorVariable, Variable
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    Multiplexer,
    SymbolicVectorSystem,
    TrajectorySource,
    ZeroOrderHold,
)
from pydrake.trajectories import PiecewisePolynomial

from biped_zmp.model.disturbances import AnkleReferenceSource, FootLoadSource, PlatformMotionSource
from biped_zmp.simulation.cascade import (
    CascadeConfig,
    CascadeDiagram,
    CascadeParts,
    build_cascade_diagram,
)
from biped_zmp.util.validation import fail

__all__ = [
    "ESTIMATOR_OUTPUTS",
    "symbolic_estimator",
    "symbolic_sliding_mode",
    "cxx_sources",
    "CXX_PARTS",
    "build_cascade_diagram_cxx",
]

#: The estimator's output ports, in the order of the symbolic system's output vector.
ESTIMATOR_OUTPUTS = (
    ("zmp", 1),
    ("total_normal_load", 1),
    ("contact_valid", 1),
    ("filtered_cell_forces", 2),
)


def symbolic_estimator(estimator) -> Diagram:
    """A C++ diagram equal to ``estimator`` (a float :class:`ForceSensorZmpEstimator`).

    Same input ports (``load_cell_forces``, ``force_noise``) and output ports (``zmp``,
    ``total_normal_load``, ``contact_valid``, ``filtered_cell_forces``); its one
    ``SymbolicVectorSystem`` holds the deviation of the estimator's state from the
    estimator's default (steady) state.
    """
    sym = estimator.ToSymbolic()
    ctx = sym.CreateDefaultContext()
    n = ctx.num_continuous_states()
    x0 = estimator.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
    dz = MakeVectorVariable(n, "estimator_deviation")
    forces = MakeVectorVariable(2, "load_cell_forces")
    noise = MakeVectorVariable(2, "force_noise")
    ctx.SetContinuousState([Expression(v) + float(c) for v, c in zip(dz, x0)])
    sym.get_load_cell_forces_input_port().FixValue(ctx, [Expression(v) for v in forces])
    sym.get_force_noise_input_port().FixValue(ctx, [Expression(v) for v in noise])
    # numpy's object-array loops report stale floating-point flags from Drake's symbolic
    # arithmetic as "invalid value" warnings: nothing is evaluated numerically here.
    with np.errstate(invalid="ignore"):
        dynamics = sym.EvalTimeDerivatives(ctx).CopyToVector()
        outputs = np.concatenate(
            [sym.GetOutputPort(name).Eval(ctx) for name, _ in ESTIMATOR_OUTPUTS]
        )
    builder = DiagramBuilder()
    svs = builder.AddNamedSystem(
        "estimator_dynamics",
        SymbolicVectorSystem(
            state=dz, input=np.concatenate([forces, noise]), dynamics=dynamics, output=outputs
        ),
    )
    mux = builder.AddNamedSystem("estimator_inputs", Multiplexer([2, 2]))
    demux = builder.AddNamedSystem(
        "estimator_outputs", Demultiplexer([size for _, size in ESTIMATOR_OUTPUTS])
    )
    builder.Connect(mux.get_output_port(), svs.get_input_port())
    builder.Connect(svs.get_output_port(), demux.get_input_port())
    builder.ExportInput(mux.get_input_port(0), "load_cell_forces")
    builder.ExportInput(mux.get_input_port(1), "force_noise")
    for i, (name, _) in enumerate(ESTIMATOR_OUTPUTS):
        builder.ExportOutput(demux.get_output_port(i), name)
    diagram = builder.Build()
    diagram.set_name("force_sensor_zmp_estimator_cxx")
    return diagram


def symbolic_sliding_mode(smc) -> Diagram:
    """A C++ diagram equal to ``smc`` (a float :class:`SlidingModeController`): the law of
    :meth:`SlidingModeController.control` as a symbolic system, sampled and held by a
    ``ZeroOrderHold`` at the controller's period (first sample at t = 0, zero before it).
    Same ports: ``motor_reference``, ``motor_state`` in; ``motor_voltage_V``,
    ``sliding_variables`` out."""
    sym = smc.ToSymbolic()
    ref = MakeVectorVariable(6, "motor_reference")
    state = MakeVectorVariable(4, "motor_state")
    law = sym.control([Expression(v) for v in ref], [Expression(v) for v in state])
    dummy = Variable("unused_state")  # see the module docstring
    builder = DiagramBuilder()
    svs = builder.AddNamedSystem(
        "sliding_mode_law",
        SymbolicVectorSystem(
            state=[dummy],
            dynamics=[Expression(0.0)],
            input=np.concatenate([ref, state]),
            output=list(law),
        ),
    )
    mux = builder.AddNamedSystem("sliding_mode_inputs", Multiplexer([6, 4]))
    hold = builder.AddNamedSystem("sliding_mode_hold", ZeroOrderHold(smc.gains.sample_period_s, 4))
    demux = builder.AddNamedSystem("sliding_mode_outputs", Demultiplexer([2, 2]))
    builder.Connect(mux.get_output_port(), svs.get_input_port())
    builder.Connect(svs.get_output_port(), hold.get_input_port())
    builder.Connect(hold.get_output_port(), demux.get_input_port())
    builder.ExportInput(mux.get_input_port(0), "motor_reference")
    builder.ExportInput(mux.get_input_port(1), "motor_state")
    builder.ExportOutput(demux.get_output_port(0), "motor_voltage_V")
    builder.ExportOutput(demux.get_output_port(1), "sliding_variables")
    diagram = builder.Build()
    diagram.set_name("sliding_mode_controller_cxx")
    return diagram


def _piecewise_constant(source, switch_times, size):
    """A TrajectorySource through ``source``'s own values at its switching times."""
    times = sorted({0.0, *[float(t) for t in switch_times if np.isfinite(t) and t > 0.0]})
    ctx = source.CreateDefaultContext()
    values = []
    for t in times:
        ctx.SetTime(t)
        values.append(np.array(source.get_output_port().Eval(ctx)))
    # A zero-order-hold PiecewisePolynomial holds the value of its last *segment*: close
    # the last one far in the future with the last value.
    times.append(times[-1] + 1e9)
    values.append(values[-1])
    return TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, np.array(values).T))


def cxx_sources(config: CascadeConfig, gamma1: float):
    """(platform, foot loads, ankle reference) systems: C++ where the Python source is
    piecewise constant in time, else the Python source."""
    platform = (
        ConstantVectorSource(np.zeros(3))
        if not config.platform_profiles
        else PlatformMotionSource(config.platform_profiles)
    )
    py_loads = FootLoadSource(config.foot_loads)
    switches = [t for ld in config.foot_loads for t in (ld.place_time_s, ld.remove_time_s)]
    if not config.foot_loads:
        loads = ConstantVectorSource(np.zeros(4))
    elif any(ld.placement_s > 0.0 for ld in config.foot_loads):
        loads = py_loads  # a gradual placement is not piecewise constant
    else:
        loads = _piecewise_constant(py_loads, switches, 4)
    ankle = (
        ConstantVectorSource(np.array([gamma1, 0.0, 0.0]))
        if config.ankle_amplitude_rad == 0.0
        else AnkleReferenceSource(
            gamma1, config.ankle_amplitude_rad, config.ankle_frequency_hz, config.ankle_start_time_s
        )
    )
    return platform, loads, ankle


#: The C++ building blocks of the one cascade assembly (no run monitors, as before).
CXX_PARTS = CascadeParts(
    estimator=symbolic_estimator,
    inner_loop=symbolic_sliding_mode,
    sources=cxx_sources,
    name="biped_zmp_cascade_cxx",
    monitors=False,
)


def build_cascade_diagram_cxx(config: CascadeConfig | None = None) -> CascadeDiagram:
    """:func:`biped_zmp.simulation.cascade.build_cascade_diagram` with the C++ estimator,
    sliding-mode law and sources (:data:`CXX_PARTS`; module docstring): the same assembly,
    exported outputs, loggers, initial state and :meth:`CascadeDiagram.simulate`;
    ``estimator`` and ``inner_loop`` are the C++ sub-diagrams.  Sensor noise, faults and the
    run monitors are not supported (use the reference diagram)."""
    config = CascadeConfig() if config is None else config
    if config.force_noise_std_N > 0:
        fail(
            "CascadeConfig.force_noise_std_N",
            "0 on the C++ fast path (use build_cascade_diagram for noise)",
            config.force_noise_std_N,
        )
    return build_cascade_diagram(config, parts=CXX_PARTS)
