"""Run monitors: tipping stops the simulation at the crossing (witness function), a NaN stops
it with the time and the system that produced it (docs/faults_and_campaigns.md)."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Gain, Integrator, Multiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from biped_zmp.model.disturbances import PlatformStep
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram
from biped_zmp.simulation.monitors import (
    GuardedSignal,
    NumericalGuard,
    RunOutcome,
    TippingMonitor,
    TippingParams,
    configure_witness_isolation,
    initialize_and_advance,
)


def _ramp_cells(rear_end, front_end, t_end=4.0):
    """Cell loads going linearly from (150, 150) N at t = 0 to the given values at t_end."""
    return PiecewisePolynomial.FirstOrderHold(
        [0.0, t_end], np.array([[150.0, rear_end], [150.0, front_end]])
    )


def _run_monitor(traj, params=None, accuracy=1e-4, t_end=4.0):
    builder = DiagramBuilder()
    src = builder.AddSystem(TrajectorySource(traj))
    mon = builder.AddSystem(TippingMonitor(params))
    mon.set_name("tipping_monitor")
    builder.Connect(src.get_output_port(), mon.get_load_cell_forces_input_port())
    sim = Simulator(builder.Build())
    ResetIntegratorFromFlags(sim, "runge_kutta3", 0.01)
    sim.get_mutable_integrator().set_fixed_step_mode(True)
    configure_witness_isolation(sim, accuracy)
    return initialize_and_advance(sim, t_end), sim


# Default foot: cells at the edges (+-0.10 m), so zmp = (front - rear) / (front + rear).
@pytest.mark.parametrize(
    "rear_end, front_end, cause, t_cross",
    [
        (-150.0, 450.0, "toe_edge", 2.0),  # zmp = 0.5 t
        (450.0, -150.0, "heel_edge", 2.0),  # zmp = -0.5 t
        (-50.0, -50.0, "lift_off", 2.95),  # total 300 - 100 t reaches 5 N at 2.95 s
    ],
)
def test_witness_stops_at_the_crossing(rear_end, front_end, cause, t_cross):
    outcome, sim = _run_monitor(_ramp_cells(rear_end, front_end))
    assert outcome.status == "tipped" and outcome.tipped
    assert outcome.cause == cause
    assert outcome.system == "tipping_monitor"
    # Stopped at the crossing, not at the end of the run nor at a later step.
    assert outcome.time_s == pytest.approx(t_cross, abs=1e-6)
    assert sim.get_context().get_time() == pytest.approx(t_cross, abs=1e-6)
    assert cause in outcome.reason and f"t = {t_cross:.6f}" in outcome.reason


def test_margin_and_supported_run_completes():
    # zmp = 0.5 t reaches 0.8 at t = 1.6 s.
    outcome, _ = _run_monitor(_ramp_cells(-150.0, 450.0), TippingParams(zmp_limit=0.8))
    assert outcome.tipped and outcome.time_s == pytest.approx(1.6, abs=1e-6)
    outcome, _ = _run_monitor(_ramp_cells(150.0, 150.0))
    assert outcome == RunOutcome("completed", 4.0)


def test_run_starting_outside_the_support_stops_at_once():
    traj = PiecewisePolynomial.ZeroOrderHold([0.0, 4.0], np.array([[0.0, 0.0], [300.0, 300.0]]))
    outcome, _ = _run_monitor(traj)  # all load on the toe cell: zmp = +1 at t = 0
    assert outcome.tipped and outcome.cause == "toe_edge" and outcome.time_s == 0.0


class _BadAfter(LeafSystem):
    """Output 1.0 until t_bad, then NaN (a source of trouble for the guard)."""

    def __init__(self, t_bad):
        super().__init__()
        self._t_bad = t_bad
        self.DeclareVectorOutputPort("y", 1, self._calc, prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        output.SetFromVector([1.0 if context.get_time() < self._t_bad else math.nan])


def test_guard_names_the_producer_and_the_time():
    builder = DiagramBuilder()
    src = builder.AddSystem(_BadAfter(0.5))
    src.set_name("bad_source")
    gain = builder.AddSystem(Gain(2.0, 1))
    gain.set_name("gain")
    builder.Connect(src.get_output_port(), gain.get_input_port())
    # Continuous state, so that the integrator takes 0.01 s steps.
    integ = builder.AddSystem(Integrator(1))
    builder.Connect(gain.get_output_port(), integ.get_input_port())
    signals = [
        GuardedSignal("gain.y", 1, ("bad_source.y",)),  # a victim, listed first
        GuardedSignal("bad_source.y", 1),
    ]
    guard = builder.AddSystem(NumericalGuard(signals))
    guard.set_name("numerical_guard")
    mux = builder.AddSystem(Multiplexer([1, 1]))
    builder.Connect(gain.get_output_port(), mux.get_input_port(0))
    builder.Connect(src.get_output_port(), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(0), guard.get_signals_input_port())
    sim = Simulator(builder.Build())
    ResetIntegratorFromFlags(sim, "runge_kutta3", 0.01)
    sim.get_mutable_integrator().set_fixed_step_mode(True)
    outcome = initialize_and_advance(sim, 2.0)
    assert outcome.status == "numerical_failure" and outcome.cause == "non_finite"
    assert outcome.system == "bad_source" and outcome.signal == "bad_source.y[0]"
    assert outcome.time_s == pytest.approx(0.5, abs=1e-9)  # the first step end at t >= 0.5
    assert "bad_source.y[0]" in outcome.reason and "t = 0.500000" in outcome.reason
    assert guard.last_trigger["all_bad"] == ["bad_source.y", "gain.y"]


def test_outcome_dict_round_trip_and_validation():
    o = RunOutcome("tipped", 1.25, "tipped: toe_edge: ...", "toe_edge", "tipping_monitor")
    assert RunOutcome.from_dict(o.to_dict()) == o
    with pytest.raises(ValueError, match="RunOutcome.status"):
        RunOutcome("fell")
    with pytest.raises(ValueError, match="GuardedSignal.label"):
        GuardedSignal("no_dot", 1)
    with pytest.raises(ValueError, match="depends_on"):
        NumericalGuard([GuardedSignal("a.y", 1, ("b.y",))])


# ------------------------------------------------------------------ the cascade, integrated
def test_cascade_stops_when_the_platform_tips_the_robot():
    """A +-0.2 rad platform step in 0.2 s: the ramp's acceleration alone carries the true ZMP
    to an edge before the ramp ends (0.5-0.7 s); the run stops there (not at the requested
    2 s), on opposite edges for opposite tilts, on the edge the true ZMP last reached."""
    causes = []
    for tilt in (0.2, -0.2):
        config = CascadeConfig(platform_profiles=[PlatformStep(tilt, 0.5, 0.2)])
        cascade = build_cascade_diagram(config)
        log = cascade.simulate(2.0)
        out = log.outcome
        last_true_zmp = float(np.asarray(log["true_zmp"])[0][-1])
        expected = "toe_edge" if last_true_zmp > 0 else "heel_edge"
        assert out.status == "tipped" and out.cause == expected
        assert out.system == "tipping_monitor"
        assert 0.5 < out.time_s < 0.7
        assert log.t[-1] <= out.time_s + 1e-12
        causes.append(out.cause)
    assert sorted(causes) == ["heel_edge", "toe_edge"]
    # The isolated crossing: the monitor's last trigger is at |zmp| = 1 to 1e-5.
    assert abs(abs(cascade.monitors.tipping.last_trigger["zmp"]) - 1.0) < 1e-5
    # The logged true ZMP approaches the edge from inside.
    z = log["true_zmp"][0]
    assert np.all(np.abs(z) < 1.0) and np.abs(z).max() > 0.9


def test_cascade_completes_and_reports_it():
    config = CascadeConfig(platform_profiles=[PlatformStep(0.02, 0.2, 0.2)])
    log = build_cascade_diagram(config).simulate(0.8)
    assert log.outcome.completed and log.outcome.time_s == pytest.approx(0.8)
    assert not log.outcome.reason


def test_cascade_monitors_can_be_switched_off():
    config = CascadeConfig(
        platform_profiles=[PlatformStep(0.2, 0.5, 0.2)], tipping=False, numerical_guard=False
    )
    cascade = build_cascade_diagram(config)
    assert cascade.monitors.tipping is None and cascade.monitors.guard is None
    log = cascade.simulate(0.7)
    assert log.outcome.completed  # nothing stops it (the model itself never falls over)
    assert np.abs(log["true_zmp"][0]).max() > 1.0
